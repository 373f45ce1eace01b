# TOP recipe r15 (docs/top_recipes.md; r14 was this with the default exploration, r12 also without the 2 ms physics step): r11 (configs/top_stiff_guided_time.yaml: the paper's TOP
# rewards and loss, linear time penalty 2.0, the speed-limit re-timer at V = 1.2 rad/s as the
# initial guess, no z, on the stiff stance) in a training env that plays the motion the
# evaluation plays:
# - the lower body's amplitude curriculum off. It scales each clip's motion towards the default
#   pose (alpha starts at 0.5, -0.1 per fall, +0.2 per standing episode): in r11's env every
#   episode of T fell, so TOP learned on shrunken versions of exactly the clips it must slow.
# - every episode from the clip's first frame, up to 60 s of execution (a T clip at the guide's
#   timing takes about 47 s). A random mid-clip start leaves the robot at rest under a motion in
#   full swing: with the stiff stance and no randomisation, 23 % of such episodes fall within 15 s
#   at a constant dt 0.05 (39 % when the start is drawn among the frames where the reference is
#   still), against 3 % from the clip start (`top_policy.diagnose`, T_train, 64 envs).
# - no physics randomisation. The stiff stance is the nominal-model baseline: with +-10 % on the
#   leg gains alone 7 of 16 T_train clips fall within 15 s at dt 0.05 (none nominal), so under
#   r11's randomisation falls came from the draw, not from the timing TOP chooses.
# - the evaluator's 2 ms physics step (the training env's default is 5 ms). With the stiff hold
#   gains a 5 ms step is what topples the robot: the guide's own timing (action 0), from the clip
#   start, no randomisation, 32 envs x 3,000 ticks of T_train: 130 falls in 136 ended episodes at
#   5 ms, 4 in 32 at 2 ms (the evaluation: 18 % of T's clips fall at this timing).
env:
  guide: speed_limit:1.2
  rewards:
    time: 2.0
  lower:
    use_latent: false
    physics_dt: 0.002
    random_start: 0.0
    episode_length: 60.0
    curriculum:
      enabled: false
    randomization:
      enabled: false
supervised_coef: 0.1
rl_coef: 0.5
supervised_masking: episode
supervised_std_grad: false
ppo:
  # exploration in the action's own units (log10 of the dt factor over the guide): 0.1 plays the
  # guide's dt x 10^N(0, 0.1), within 0.8-1.26x at one sigma; the default 0.3 (0.5-2x, and
  # growing to 0.36 under the entropy bonus) made training episodes fall at timings the
  # deterministic policy never plays
  init_std: 0.1
  entropy_coef: 0.0
  # the first policy is the guide itself (a = 0), as the supervised term's target
  zero_init_actions: true
