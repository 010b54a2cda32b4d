# The CPU-scale study (RESULTS.md): applied on top of each configs/paper/*.yaml by
#   jointpred experiment --models all --configs configs/paper --overlay configs/study/cpu.yaml ...
# Narrower and shorter than the paper so that all six models train, evaluate and time on a
# synthetic data set in well under an hour on 2 cores: D = 32, 4 heads, two SFT layers for the
# SIMPL-based models and one per stack for the CVAEs (two at inference, the paper's 4 : 4 ratio
# halved), 25 epochs for every model, batch 8, the step schedule scaled down (2e-3, then 2e-4
# from epoch 20; a larger step stalls the one-mode CVAE decoders, docs/models.md).
model:
  d_embed: 32
  n_scene_head: 4
  n_scene_layer: 2
  cvae_sft_layers: 1
optim:
  lr: 2.0e-3
  decay_epoch: 20
  lr_decayed: 2.0e-4
run:
  epochs: 25
  batch_size: 8
  val_batch_size: 16
