# The encoder E' of the paper's "Analysis of Lower-Body Policy Changes" (appendix,
# tab:top_dependency): the prior of configs/vae_mtr.yaml with the window half-length W reduced
# from 30 to 15 frames (0.6 s of past and future instead of 1.2 s), the latent kept at 64 so that
# the policies' observations keep their shape. Everything else, data and schedule included, is
# configs/vae_mtr.yaml's.
model:
  window_half: 15
train:
  epochs: 21
  center_stride: 20
  eval_stride: 4
  threads: 1
  max_minutes: 90
data:
  train: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
