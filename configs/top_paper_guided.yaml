# TOP recipe r9 (docs/top_recipes.md): the paper's TOP rewards (the TopRewardWeights defaults,
# table "REWARDS OF TOP") and loss (L_total = 0.1 L_sup + 0.5 L_RL, L_sup dropped on episodes that
# end in a fall: the replay of standing episodes), with the speed-limit re-timer at V = 0.8 rad/s
# as the initial guess: the action is a log-residual over its chunk (a = 0 plays the guess) and
# L_sup pulls towards it. V = 0.8 is the speed-limit sweep's fastest setting within 6 points of
# its best on 16 T_train clips (87.5 % in 68.8 s against 93.8 % in 85.4 s at V = 0.65).
env:
  guide: speed_limit:0.8
supervised_coef: 0.1
rl_coef: 0.5
supervised_masking: episode
supervised_std_grad: false
