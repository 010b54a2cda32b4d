# Paper model (1) Marginal Recombination: SIMPL trained with its own marginal loss; its worlds are
# the top-K joint combinations of the marginal modes (beam search, `predict --worlds auto`).
model:
  kind: simpl
  decoder: mlp
  d_embed: 128
  n_scene_layer: 4
  n_scene_head: 8
  dropout: 0.1
  num_modes: 6
  pred_steps: 60
  bezier_order: 7
  anchor_layers: 2
loss:
  kind: simpl
  cls_coef: 0.1
  reg_coef: 0.9
  yaw_loss: true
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
  epochs: 50
