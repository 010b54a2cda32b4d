# Paper model (6) CVAE Large Beta: prior, posterior and decoder with two SFT layers each (four at
# inference), D_B = 32 (ablation: --set model.latent_dim=64), ELBO with beta = 0.5, 80 epochs.
# Inference samples K latents from the prior; world 1 = the prior mean (variant b) unless
# --set model.mean_first=false (variant a).
model:
  kind: cvae
  decoder: mlp
  d_embed: 128
  n_scene_head: 8
  dropout: 0.1
  num_modes: 6
  pred_steps: 60
  bezier_order: 7
  latent_dim: 32
  cvae_sft_layers: 2
  mean_first: true
loss:
  kind: elbo
  beta: 0.5
optim:
  schedule: step
  lr: 1.0e-3
  decay_epoch: 40
  lr_decayed: 1.0e-4
data:
  augment: true
  flip_probability: 0.3
run:
  batch_size: 16
  seed: 42
  epochs: 80
