# TOP recipe r20 (docs/top_recipes.md, seventh round): TOP on the learned residual over the
# stiff stance (models/lower_body_residual, lower-body recipe L3), in the env of r15: every
# episode from its clip's first frame, up to 60 s, the evaluator's 2 ms step, nothing
# randomised, the paper's TOP rewards and loss plus the time penalty of r11 (2.0), exploration
# 0.1 around a first policy that is the guide itself.
#
# The guide is the speed limit at 2.5 rad/s, the report's sweep pick on this lower body (the
# fastest setting that stands on >= 95 % of the first 16 T_train clips and on all of the first 16
# M_train clips: T_train 100 % in 24.1 s; 2.0: 100 % in 29.2 s; 3.0: 87.5 % in 20.8 s), where on
# the stiff stance 1.2 was the fastest that stood (16 in 47.0 s). Recipe r19 was this with the
# guide at 2.0. z: the lower body's prior, models/vae_mtr (the
# leg gains, history and action scale come from the lower body's metadata).
encoder: models/vae_mtr
lower_policy: models/lower_body_residual
env:
  guide: speed_limit:2.5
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
