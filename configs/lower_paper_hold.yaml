# Lower body recipe L1 (docs/lower_recipes.md): the paper's reward and randomisation tables (the
# RewardWeights / DomainRandomization defaults, scaled to the G1 as their docstring says) on the
# robot module's stiff hold gains (hip 600, knee 900, ankle 500 N m/rad): zero action is the
# stiff stance, the no-learning baseline that stands on T at dt 0.05 where the unitree_rl_gym
# gains (hip 100, knee 150, ankle 40) need the policy to balance actively. The exploration noise
# starts at 0.2 (0.05 rad, 30 N m at the hips) instead of 0.5: at these gains 0.5 shakes the
# robot over before it learns anything.
#
# One deviation from the tables: pushes of 0.3 m/s (the paper: 1.0 m/s). With 1.0 m/s every
# episode fell at its first push (fall rate 1.000 over the first 125 iterations, the curriculum
# down to alpha 0.10): a G1 standing without a step cannot take it (capture point 1.0 x sqrt(0.7 /
# 9.81) = 0.27 m ahead, its toes 0.09 m). 0.3 m/s (0.08 m) is the committed policy's fine-tuning
# value. The angular push (0.4 rad/s) and the disturbances are the table's.
env:
  leg_gains: hold
  randomization:
    push_velocity: 0.3
ppo:
  init_std: 0.2
  zero_init_actions: true
dataset: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
# the actor starts at mean action 0 (output layer zeroed): the stiff stance itself
