# Overrides for continuing models/lower_body (iteration 2500, trained on M only) on M + T + R.
# Applied on top of the run's saved config.yaml by:
#   top train lower --out models/lower_body --resume --config configs/lower_finetune.yaml
# Why: at iteration 2500 the policy falls quasi-statically on T's poses (overhead, dance,
# asymmetric swings) even at dt = 0.05, and on the teleop session's arm-out-to-the-side reach,
# because it never saw those postures; R (uniform random keyposes, training only) covers what a
# teleoperator can reach. Its amplitude curriculum had also stalled at alpha ~0.8 with a 0.4-0.6
# fall rate under 0.5 m/s pushes every 5 s: pushes and base torques are softened (neither the
# evaluation nor TOP's training pushes the robot).
dataset: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
ppo:
  iterations: 3800
env:
  randomization:
    push_velocity: 0.3
    disturbance_torque: 5.0
  # The dataset changed, so the per-clip amplitude curriculum restarts; from 0.5 (the first try)
  # it hardly moved: 650 clips, each drawn about once per 200 iterations, gaining +0.2 per
  # success and losing 0.1 per fall at a 0.55 fall rate (alpha 0.50 -> 0.51 in 75 iterations).
  # Restart at 0.8, where M's clips had plateaued.
  curriculum:
    initial: 0.8
