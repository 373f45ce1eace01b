# The lower body of the paper's "Analysis of Lower-Body Policy Changes" (appendix,
# tab:top_dependency), row "RL with dataset M'": recipe L3 (configs/lower_stiff_nominal.yaml,
# models/lower_body_residual) trained on half of the motion clips. The committed residual trains
# on the M + T + R training splits; M' is the first half of each (150 + 100 + 75 clips), which the
# generator makes with --clips (its clips are drawn per index, so the first N clips of a split
# are the same whatever N):
#   top dataset generate --set M --split train --clips 150 --seed 0 --out cache/datasets/M_train150
#   top dataset generate --set T --split train --clips 100 --seed 0 --out cache/datasets/T_train100
#   top dataset generate --set R --split train --clips 75 --seed 0 --out cache/datasets/R_train75
# Everything else is L3's, the iteration budget included (--iterations 2000).
encoder: models/vae_mtr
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
dataset: cache/datasets/M_train150,cache/datasets/T_train100,cache/datasets/R_train75
