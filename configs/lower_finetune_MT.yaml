# Overrides for continuing models/lower_body (iteration 2500, trained on M only) on M + T.
# Applied on top of the run's saved config.yaml by:
#   top train lower --out models/lower_body --resume --config configs/lower_finetune_MT.yaml
# Why: at iteration 2500 the policy falls quasi-statically on T's poses (overhead, dance,
# asymmetric swings) even at dt = 0.05, because it never saw them; and its amplitude curriculum
# had stalled at alpha ~0.8 with a 0.4-0.6 fall rate under 0.5 m/s pushes every 5 s.
# Pushes and base torques are softened (neither the evaluation nor TOP's training pushes the robot).
dataset: cache/datasets/M_train,cache/datasets/T_train
ppo:
  iterations: 3800
env:
  randomization:
    push_velocity: 0.3
    disturbance_torque: 5.0
