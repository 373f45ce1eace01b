# Second stage of the committed TOP (after configs/top_no_sup.yaml): the paper's supervised term
# switched on at its printed weight, 0.1 L_sup + 0.5 L_RL, L_sup dropped on whole falling
# episodes (replay of standing episodes, filled from the resume on: empty for the first ~31
# iterations, the length of an episode that stands), no L_sup gradient into the std, NLL per
# predicted dt. Why two stages: trained from the start with L_sup (three runs) the policy went to
# the original timing on every clip before PPO had learned which clips need slowing; after PPO
# alone had learned it, L_sup pulls towards the original timing where episodes stand.
supervised_coef: 0.1
supervised_masking: episode
supervised_std_grad: false
supervised_reduction: mean
