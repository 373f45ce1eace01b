# TOP recipe r21 (docs/top_recipes.md, seventh round): TOP on the learned residual over the
# stiff stance (models/lower_body_residual, lower-body recipe L3), in the env of r15: every
# episode from its clip's first frame, up to 60 s, the evaluator's 2 ms step, nothing
# randomised, the paper's TOP rewards and loss plus the time penalty of r11 (2.0), exploration
# 0.1 around a first policy that is the guide itself.
#
# The guide is the speed limit at 3.0 rad/s, faster than the fastest setting that stands the
# training clips (2.5: T_train first 16 100 % in 24.1 s; 3.0: 87.5 % in 20.8 s). Recipes r19
# (guide 2.0) and r20 (2.5) never fell after iteration 100, so the RL term had no fall to learn
# from and TOP played as its guide; at 3.0 the guide falls on some training clips and slowing
# those is what the policy can learn. r19 and r20 reproduce from their resolved configs in
# docs/top_recipes/. z: the lower body's prior, models/vae_mtr (the leg gains, history and
# action scale come from the lower body's metadata).
encoder: models/vae_mtr
lower_policy: models/lower_body_residual
env:
  guide: speed_limit:3.0
  rewards:
    time: 2.0
  lower:
    physics_dt: 0.002
    random_start: 0.0
    episode_length: 60.0
    curriculum:
      enabled: false
    randomization:
      enabled: false
supervised_coef: 0.1
rl_coef: 0.5
supervised_masking: episode
supervised_std_grad: false
ppo:
  iterations: 500
  init_std: 0.1
  entropy_coef: 0.0
  zero_init_actions: true
dataset: cache/datasets/M_train,cache/datasets/T_train
