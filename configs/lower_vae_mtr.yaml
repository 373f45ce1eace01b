# The lower body on the motion prior trained on M + T + R (models/vae_mtr), fine-tuned from
# models/lower_body at iteration 3800 (same rewards, randomisation and data as its last stage,
# configs/lower_finetune_full.yaml; only z changes):
#   mkdir -p models/lower_body_mtr && cp models/lower_body/{model_3800.pt,config.yaml,train_log.csv} models/lower_body_mtr/
#   top train lower --out models/lower_body_mtr --resume --config configs/lower_vae_mtr.yaml
encoder: models/vae_mtr
dataset: cache/datasets/M_train,cache/datasets/T_train,cache/datasets/R_train
ppo:
  iterations: 4800
