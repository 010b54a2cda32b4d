// SIMPL's marginal winner-takes-all loss (simpl-spec.md §4, `simpl/av2_loss_fn.py`):
// max-margin classification on the mode probabilities, SmoothL1 regression of the best mode and
// a heading (yaw) loss on its velocities; the best mode is chosen per actor at its last valid
// future step.
#pragma once

#include <torch/types.h>

#include <string>

#include "jp/core/status.h"
#include "jp/data/scene_targets.h"
#include "jp/models/model_output.h"

namespace jp::losses {

struct SimplLossOptions {
  double cls_coef = 0.1;    // weight of the classification term
  double reg_coef = 0.9;    // weight of the regression term
  double yaw_coef = 1.0;    // weight of the yaw term (the reference adds it with weight 1)
  double margin = 0.2;      // `mgn`: hinge margin on probability differences
  double cls_th_m = 2.0;    // `cls_th`: actors whose best mode misses by >= this are not classified
  double cls_ignore_m = 0.2;  // `cls_ignore`: modes within this of the best endpoint are not pushed down
  bool yaw_loss = true;     // add the yaw term

  // Names the first bad field.
  Status validate() const;
};

// The loss and its weighted parts (0-d f32 tensors on the outputs' device; `loss` carries the
// graph). `num_actors` is the number of actors with a valid future step at index >= 1 (§4.1).
struct LossTerms {
  torch::Tensor loss;
  torch::Tensor cls_loss;
  torch::Tensor reg_loss;
  torch::Tensor yaw_loss;
  torch::Tensor kl_loss;  // beta * KL (the CVAE's ELBO); zero for the other losses
  int64_t num_actors = 0;
};

// The best mode per actor at the actor's last valid future step (§4.1-2), for every actor row
// (actors without any valid future step get index 0); [sum N_a] i64. `trajectories` is
// [M, K, T, 2], `pos_fut` [M, T, 2], `has_fut` [M, T] bool.
torch::Tensor best_mode_at_last_valid_step(const torch::Tensor& trajectories,
                                           const torch::Tensor& pos_fut,
                                           const torch::Tensor& has_fut);

// Contract: output and targets describe the same actors (rows), horizons equal.
LossTerms simpl_loss(const models::ModelOutput& output, const data::SceneTargets& targets,
                     const SimplLossOptions& options = {});

}  // namespace jp::losses
