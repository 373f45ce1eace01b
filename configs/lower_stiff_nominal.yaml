# Lower body recipe L3 (docs/lower_recipes.md): a learned residual over the stiff stance, trained
# on the nominal model. L2 (the same residual under a randomisation curriculum) ended below its own
# starting point on the nominal model (T at dt 0.05: 45 % against the zero action's 95 %), with
# the randomisation grown and the motion shrunk by the amplitude curriculum at once. L3 asks the
# question alone: can PPO improve the stiff stance on the motion it falls under, full amplitude
# from the first episode, with nothing randomised?
#
# - leg_gains hold, the actor's output layer zeroed: the first policy is the stiff stance.
# - the critic learns that policy's returns for 50 iterations before the actor moves
#   (actor_warmup_iterations), so the first actor steps follow a trained value function.
# - exploration std 0.05 (measured in L2's probe: 0.1 shakes the stance over), entropy 0.001 so
#   the bonus does not grow it back.
# - dt per episode in [0.01, 0.06]: the speeds where the stiff stance falls (T at 0.01: 12.7 %;
#   at 0.05: 96.4 %); slower playback is near static and the stance holds it.
# - the evaluator's 2 ms physics step; z of the M + T + R prior (models/vae_mtr).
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
  iterations: 3000
  init_std: 0.05
  entropy_coef: 0.001
  zero_init_actions: true
  actor_warmup_iterations: 50
dataset: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
