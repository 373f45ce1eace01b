# Lower body recipe L2 (docs/lower_recipes.md): L1 (the paper's reward and randomisation tables
# on the stiff hold gains, the first policy the stiff stance itself) with the randomisation
# ranges grown by a curriculum instead of drawn at full width from the first episode. L1 failed
# because the stiff stance falls under the randomisation itself (42 of 16 x 10 s episodes on
# M_train; a 0.5 kg payload alone tips it over), so PPO never saw a standing episode to improve
# on. Here the ranges start at the nominal model (level 0, where the stiff stance stands) and
# widen by 0.1 each time 128 more episodes have ended with under 30 % falls, narrowing again
# above 60 %: the policy learns to compensate one model error at a time.
#
# Exploration noise 0.05 (L1: 0.2). Measured here, the stiff stance at the nominal model, random
# dt in [0.01, 0.1], random starts, amplitude 0.5, 32 envs x 10 s (2 ms step): with zero action 3
# falls in 32 episodes; with Gaussian action noise std 0.02 / 0.05 / 0.1 / 0.2, 5 / 9 / 54 / 216
# falls (0.2 shakes every episode over in about a second: it, not the randomisation alone, is
# why L1 never stood).
#
# Also: the motion prior trained on M + T + R (models/vae_mtr), and the evaluator's 2 ms physics
# step (at 5 ms the stiff gains topple on their own at fast timings, docs/top_recipes.md,
# fourth round). Pushes 0.3 m/s as in L1 (why: L1's first attempt).
encoder: models/vae_mtr
env:
  leg_gains: hold
  physics_dt: 0.002
  randomization:
    push_velocity: 0.3
  randomization_curriculum:
    enabled: true
    initial: 0.0
    step: 0.1
    window: 128
    raise_below: 0.3
    lower_above: 0.6
ppo:
  iterations: 3000
  init_std: 0.05
  zero_init_actions: true
dataset: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
