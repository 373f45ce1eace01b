# Eighth TOP recipe (r8, docs/top_recipes.md): r7's env (every episode from its clip's first frame,
# up to 60 s, configs/top_from_start.yaml) with the paper's supervised term at its printed weight,
# 0.1 L_sup + 0.5 L_RL, per predicted dt (the r3 settings: dropped on whole falling episodes, no
# gradient into the std). Why: in the random-start env (r3) L_sup pulled every clip to the
# original timing because slowing saved few training episodes; from the clip start slowing saves
# most T episodes (fall rate 95 % at dt 0.01, 16 % at 0.05), so PPO's advantage may now hold
# against it.
supervised_coef: 0.1
supervised_masking: episode
supervised_std_grad: false
supervised_reduction: mean
env:
  lower:
    random_start: 0.0
    episode_length: 60.0
