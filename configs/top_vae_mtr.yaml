# TOP recipe r9 (configs/top_paper_guided.yaml, models/top) with one change upstream: z from the
# motion prior trained on M + T + R (models/vae_mtr), on the lower body fine-tuned on that z
# (models/lower_body_mtr). Everything else is r9's, so the comparison with models/top measures
# what a prior that describes T gives TOP:
#   top train top --out models/top_mtr --lower models/lower_body_mtr --iterations 500 --seed 0 \
#     --dataset cache/datasets/M_train,cache/datasets/T_train --config configs/top_vae_mtr.yaml
encoder: models/vae_mtr
env:
  guide: speed_limit:0.8
supervised_coef: 0.1
rl_coef: 0.5
supervised_masking: episode
supervised_std_grad: false
