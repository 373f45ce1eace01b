# Fourth TOP recipe: as configs/top_episode_mask.yaml (episode-level fall masking, no L_sup
# gradient into the std, NLL per predicted dt) with L_sup weighted 0.02 instead of 0.1 (against
# L_RL's 0.5). Why: the weight of an NLL depends on the action scale and std; at 0.1 the
# third recipe settled at a training dt mean of 0.016 s (T success 25 % on 8 clips, like the
# committed model), and with L_sup off (0.0) PPO alone kept dt near 0.05 everywhere.
supervised_masking: episode
supervised_std_grad: false
supervised_reduction: mean
supervised_coef: 0.02
