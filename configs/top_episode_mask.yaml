# Third TOP recipe (see top_policies/top_policy/ppo.py and config.py): L_sup dropped on whole
# falling episodes (replay of standing episodes), no L_sup gradient into the action std, and the
# NLL per predicted dt ("mean") instead of the joint NLL of the chunk.
supervised_masking: episode
supervised_std_grad: false
supervised_reduction: mean
