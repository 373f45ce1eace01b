# The lower body of the paper's "Analysis of Lower-Body Policy Changes" (appendix,
# tab:top_dependency), row "RL with encoder E'": recipe L3 (configs/lower_stiff_nominal.yaml,
# models/lower_body_residual) on the z of the W = 15 prior E' (configs/vae_mtr_w15.yaml,
# models/vae_mtr_w15: the committed prior's data and schedule with half its window, the same
# 64-d latent). Everything else is L3's, the iteration budget included (--iterations 2000).
encoder: models/vae_mtr_w15
env:
  leg_gains: hold
  physics_dt: 0.002
  dt_range: [0.01, 0.06]
  randomization:
    enabled: false
  curriculum:
    enabled: false
ppo:
  iterations: 2000
  init_std: 0.05
  entropy_coef: 0.001
  zero_init_actions: true
  actor_warmup_iterations: 50
dataset: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
