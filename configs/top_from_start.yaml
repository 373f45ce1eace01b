# Seventh TOP recipe (r7, docs/top_recipes.md): PPO alone as configs/top_no_sup.yaml, with every
# training episode starting at the first frame of its clip and lasting up to 60 s of execution.
# Why: with the default random starts (anywhere in the first 70 % of a clip, the robot at rest in
# a mid-motion pose) T falls in the training env at every dt (episode fall rate at a constant dt
# 0.05: 63 % with randomisation, 67 % without), while from the clip start, played to the end, it
# falls 16 % at dt 0.05 and 95 % at 0.01 (the evaluation's 16 % and 84 %): the env the policy
# learned in undervalued slowing. 60 s covers a 15 s clip at dt 0.04 (later ticks are cut as time
# outs, which PPO bootstraps). Randomisation of the physics stays on.
supervised_coef: 0.0
supervised_masking: episode
supervised_std_grad: false
env:
  lower:
    random_start: 0.0
    episode_length: 60.0
