# SIMPL as trained in the paper (Section V): D = 128, four SFT layers, K = 6, batch 16,
# Adam 1e-3 reduced to 1e-4 after epoch 40, 50 epochs, the reference flip augmentation.
# `--set optim.schedule=polyline` gives the SIMPL reference's own PolylineLR instead.
model:
  kind: simpl
  d_embed: 128
  n_scene_layer: 4
  n_scene_head: 8
  dropout: 0.1
  num_modes: 6
  pred_steps: 60
  bezier_order: 7
loss:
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
  epochs: 50
  batch_size: 16
  seed: 42
