# Study model (1) Marginal Recombination at CPU scale: the SIMPL of configs/demo.yaml (D = 32, one
# SFT layer, two FPN scales, every scored actor classified, clip 5) for 20 epochs of batch 16,
# Adam 3e-3 after a short warm-up and down to 2e-4 in the last epoch. Models (2)-(6) start from
# its weights (`experiment --warm-start marginal_recombination`). Why each setting, and the runs
# that chose it: docs/models.md, "The study's recipe".
model:
  kind: simpl
  decoder: mlp
  d_embed: 32
  n_scene_layer: 1
  n_scene_head: 4
  n_fpn_scale: 2
  dropout: 0.1
  num_modes: 6
loss:
  kind: simpl
  scored_only: true
  cls_th_m: 1000.0
optim:
  schedule: polyline
  polyline_epochs: [0, 0.3, 12, 19]
  polyline_values: [1.0e-3, 3.0e-3, 3.0e-3, 2.0e-4]
  grad_clip_norm: 5.0
data:
  augment: true
run:
  epochs: 20
  batch_size: 16
  val_batch_size: 16
  seed: 42
