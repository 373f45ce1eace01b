# Lower body recipe L3h (docs/lower_recipes.md): L3 (configs/lower_stiff_nominal.yaml) with the
# actor's proprio history read through the HIM-style history encoder (ppo.history_encoder,
# top_policies/lower_body/history_encoder.py) instead of as raw stacked frames. Everything else,
# the seed included, is L3's, so the two training curves and evaluations compare the history
# encodings alone.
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
  iterations: 1000
  init_std: 0.05
  entropy_coef: 0.001
  zero_init_actions: true
  actor_warmup_iterations: 50
  history_encoder: true
dataset: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
