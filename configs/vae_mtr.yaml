# Motion prior trained on every motion the lower body and TOP train on: the training splits of
# M, T and R (`top dataset generate --split train`, 300 + 200 + 150 clips). W = 30 and the
# 64-d latent follow docs/vae_sensitivity.md (W = 30 has the lowest validation loss of 15/30/60;
# the latent sizes 32/64/128 are within 10 % of each other, and 64 is the paper's). The rest is
# the shipped model's recipe (models/vae/train_config.yaml); the window-centre stride grows
# from 8 to 20 source frames so that an epoch over 2.4x the clips costs about the same steps.
train:
  epochs: 21            # 3 per KL cycle (7 cycles)
  center_stride: 20     # an epoch = one window every 20 source frames (0.2 s) of each clip, random phase
  eval_stride: 4        # validation/test windows every 0.04 s
  threads: 1
  max_minutes: 90       # safety cap on the wall-clock budget
data:
  train: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
