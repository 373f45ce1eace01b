# TOP recipe r16 (docs/top_recipes.md; r13 was this with the default exploration): r9 (configs/top_paper_guided.yaml: the paper's TOP rewards
# and loss, the speed-limit re-timer at V = 0.8 rad/s as the initial guess) on the committed
# learned lower body, in a training env that plays the motion the evaluation plays, and with the
# linear time penalty (2.0) that r11 needed for anything to pay for speed:
# - the lower body's amplitude curriculum off (in r9's env it shrank every clip that fell towards
#   the default pose, so TOP learned on easier versions of the clips it must slow);
# - every episode from the clip's first frame, up to 60 s of execution (a random mid-clip start
#   leaves the robot at rest under a motion in full swing).
# The physics randomisation of the TOP env stays (the learned lower body was trained under it).
env:
  guide: speed_limit:0.8
  rewards:
    time: 2.0
  lower:
    random_start: 0.0
    episode_length: 60.0
    curriculum:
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
