# Second stage of the M + T + R fine-tuning of models/lower_body, from iteration 2925:
#   top train lower --out models/lower_body --resume --config configs/lower_finetune_full.yaml
# Stage one (configs/lower_finetune.yaml, iterations 2500-2925) kept the amplitude curriculum;
# it sat at alpha 0.77 and the policy at iteration 2850 still fell on 9 of 10 T test clips at
# dt 0.05: as the arms went overhead at full amplitude (shoulder pitch -2.5 rad, beyond the
# curriculum's 0.77) it straightened the knees and tipped backwards. This stage trains at the
# amplitude the evaluation uses (curriculum off: alpha = 1 for every clip).
dataset: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
ppo:
  iterations: 3800
env:
  randomization:
    push_velocity: 0.3
    disturbance_torque: 5.0
  curriculum:
    enabled: false
