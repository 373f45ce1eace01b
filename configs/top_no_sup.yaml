# TOP with the supervised term off (PPO alone), episode-level masking settings kept so the run
# differs from configs/top_episode_mask.yaml only in supervised_coef. Why this run exists: with
# L_sup at 0.1 (and at 0.02) the policy drifted to the original timing on every clip within
# 150-200 iterations; PPO alone kept dt near 0.05 at first and, by iteration 500, played the
# clips of M faster than those of T (8 training clips each).
supervised_coef: 0.0
supervised_masking: episode
supervised_std_grad: false
