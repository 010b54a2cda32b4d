# The recipe of `jointpred demo` (embedded in the binary): a small SIMPL that learns within about
# two minutes on one core of a 2-core machine, on the demo's 480 training scenes of the
# interaction benchmark (600 scenarios). What differs from the paper's SIMPL and why (measured;
# docs/models.md, "The demo's recipe", has the runs):
# - D = 32, one SFT layer, and an ActorNet of two FPN scales (widths 32, 64 instead of up to 256):
#   at D = 32 the SFT layers and the four-scale ActorNet are most of the step time (one layer:
#   13.8 scenes/s against 8.6 with two);
# - the loss on the scored actors only (loss.scored_only), the ones the multi-world metrics judge;
# - the classification on every actor (loss.cls_th_m: 1000 m instead of 2 m): with the reference's
#   2 m, a short run classifies only the actors it already predicts within 2 m, the slow ones, and
#   the classifier learns to favour the slow mode: the most probable world of a moving actor
#   becomes its worst (recombined focal minFDE 15-18 m against 8.5-9 m with this setting);
# - Adam at 3e-3 after a short warm-up (polyline schedule), batch 8, gradients clipped at norm 5,
#   down to 2e-4 at epoch 12: SIMPL's outputs are metres with no output scaling, and at 1e-3 a
#   few epochs only begin to learn. The earlier 4.5e-3 at batch 4 on 320 scenes beat constant
#   velocity at one seed and lost at others (its mode classifier ranked the best mode last).
model:
  kind: simpl
  d_embed: 32
  n_scene_layer: 1
  n_scene_head: 4
  n_fpn_scale: 2
  dropout: 0.1
  num_modes: 6
loss:
  scored_only: true
  cls_th_m: 1000.0
optim:
  schedule: polyline
  polyline_epochs: [0, 0.3, 8, 12]
  polyline_values: [1.0e-3, 3.0e-3, 3.0e-3, 2.0e-4]
  grad_clip_norm: 5.0
data:
  augment: true
run:
  epochs: 12
  batch_size: 8
  val_batch_size: 16
  seed: 42
