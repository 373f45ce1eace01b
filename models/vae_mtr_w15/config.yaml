model:
  window_half: 15
  latent_dim: 64
  channels:
  - 64
  - 128
  - 192
  - 192
  first_kernel: 5
loss:
  w_rot: 1.0
  w_q: 1.0
  w_dq: 0.5
  beta_max: 0.002
  kl_cycles: 7
  kl_ratio: 0.5
train:
  epochs: 21
  batch_size: 512
  lr: 0.001
  lr_min: 1.0e-05
  warmup_steps: 200
  restart_warmup: 0.1
  seed: 0
  threads: 1
  val_fraction: 0.1
  center_stride: 20
  max_minutes: 90.0
  max_batches_per_epoch: 0
  eval_stride: 4
data:
  train: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
  val: ''
  test:
    M: bags/eval_M
    T: bags/eval_T
  source_period: 0.01
  control_period: 0.02
  max_clips: 0
robot: unitree_g1
