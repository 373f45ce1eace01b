# TOP recipe r18 (docs/top_recipes.md): r17 with every episode running to 60 s (end_after_clip
# -1). r17 was: r15 (configs/top_stiff_full_motion.yaml: the paper's TOP
# rewards and loss, linear time penalty 2.0, the speed-limit re-timer at V = 1.2 rad/s as the
# guide, on the stiff stance, every episode from the clip's first frame on the evaluator's 2 ms
# physics, no randomisation, exploration std 0.1, first policy = the guide) with two changes:
# - L_sup's target is the clip's timing label instead of the guide's constant guess: per tick the
#   speed-limit chunk at the fastest V of a ladder at which that training clip stands
#   (`top label-timing`, models/timing_labels/). Only training clips are labelled.
# - TOP sees z from the prior trained on M + T + R (models/vae_mtr); the stiff legs ignore it.
# - an episode ends 0.5 s after its clip's last frame (the evaluator's settle), instead of
#   standing at the last frame until 60 s: a T clip at the guide's timing takes ~47 s, an M clip
#   ~12.5 s, so most of r15's env steps were spent after the motion, and its first episodes ended
#   (and fed L_sup's replay) only at iteration ~125.
# The replay of standing episodes holds 200,000 ticks (the default 30,000 is ten 60 s episodes).
env:
  guide: speed_limit:1.2
  rewards:
    time: 2.0
  lower:
    use_latent: true
    physics_dt: 0.002
    random_start: 0.0
    episode_length: 60.0
    end_after_clip: -1.0
    curriculum:
      enabled: false
    randomization:
      enabled: false
supervised_coef: 0.1
rl_coef: 0.5
supervised_masking: episode
supervised_std_grad: false
supervised_replay: 200000
supervised_labels: models/timing_labels/M_train100.json,models/timing_labels/T_train.json
encoder: models/vae_mtr
ppo:
  init_std: 0.1
  entropy_coef: 0.0
  zero_init_actions: true
