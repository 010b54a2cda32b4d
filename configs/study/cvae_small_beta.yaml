# Study model (5) CVAE Small Beta at CPU scale: D = 32, one SFT layer per stack (prior, posterior,
# decoder), latent D_B = 32, encoders started from model (1)'s trained weights, ELBO on the scored
# actors for 12 epochs of batch 16 (Adam 3e-3, down to 2e-4 in the last epoch), clipped at norm 1.
model:
  kind: cvae
  decoder: mlp
  d_embed: 32
  n_scene_head: 4
  n_fpn_scale: 2
  dropout: 0.1
  num_modes: 6
  latent_dim: 32
  cvae_sft_layers: 1
  mean_first: true
loss:
  kind: elbo
  beta: 0.05
  scored_only: true
optim:
  schedule: polyline
  polyline_epochs: [0, 0.3, 7, 11]
  polyline_values: [5.0e-4, 3.0e-3, 3.0e-3, 2.0e-4]
  grad_clip_norm: 1.0
data:
  augment: true
run:
  epochs: 12
  batch_size: 16
  val_batch_size: 16
  seed: 42
