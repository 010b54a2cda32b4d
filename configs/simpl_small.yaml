# A small SIMPL for quick CPU runs on the synthetic data (minutes, not days): D = 32, two SFT
# layers, K = 6, 8 epochs with the step schedule scaled down.
model:
  kind: simpl
  d_embed: 32
  n_scene_layer: 2
  n_scene_head: 4
  dropout: 0.1
  num_modes: 6
optim:
  schedule: step
  lr: 2.0e-3
  decay_epoch: 6
  lr_decayed: 2.0e-4
data:
  augment: true
run:
  epochs: 8
  batch_size: 8
  val_batch_size: 16
  seed: 42
