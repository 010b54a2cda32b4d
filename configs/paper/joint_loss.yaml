# Paper model (2) Joint Loss: SIMPL's architecture trained with the scene-level loss (Section IV-B);
# world k = every actor's mode k, ranked by the pooled scene scores (docs/models.md).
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
  kind: scene
  lambda_reg: 1.0
  lambda_cls: 0.1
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
