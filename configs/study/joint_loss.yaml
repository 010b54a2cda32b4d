# Study model (2) Joint Loss: SIMPL's decoder, scene-level loss, at CPU scale: model (1)'s encoder and
# width, started from its trained weights (every tensor whose name and shape match), then trained
# with the scene-level loss on the scored actors for 10 epochs of batch 16 (Adam 2e-3, down to
# 2e-4 in the last epoch); clipped at norm 1 (docs/models.md: the
# scene-level loss snaps back to "stay where you are" at large steps without clipping).
model:
  kind: simpl
  decoder: mlp
  d_embed: 32
  n_scene_layer: 1
  n_scene_head: 4
  n_fpn_scale: 2
  dropout: 0.1
  num_modes: 6
  anchor_layers: 2
loss:
  kind: scene
  lambda_reg: 1.0
  lambda_cls: 0.1
  scored_only: true
optim:
  schedule: polyline
  polyline_epochs: [0, 0.3, 6, 9]
  polyline_values: [5.0e-4, 2.0e-3, 2.0e-3, 2.0e-4]
  grad_clip_norm: 1.0
data:
  augment: true
run:
  epochs: 10
  batch_size: 16
  val_batch_size: 16
  seed: 42
