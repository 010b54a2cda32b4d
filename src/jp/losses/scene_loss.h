// Scene-level losses for the joint models (paper Section IV-B, after Scene Transformer / HDGT)
// and the CVAE's ELBO (Section IV-C, after ILVM).
//
// Scene loss: every actor's k-th trajectory belongs to scene mode k. Per scene and mode,
//   reg_k = sum over valid (actor, step) of SmoothL1(y^k - y) (summed over x, y) / #valid,
// i.e. the paper's 1/(N_a T) average restricted to the steps that have ground truth (and the
// actors in TRAIN_MASK). L_reg = reg_{k*} with k* = argmin_k reg_k (winner-takes-all per scene);
// L_cls = cross-entropy of the scene logits against k*; loss = lambda_reg L_reg + lambda_cls L_cls,
// averaged over the scenes of the batch that have any valid step.
//
// ELBO: L_reg of the single decoded mode (the scene loss's regression with K = 1) plus
// beta * KL, the KL(q || p) of each actor (summed over latent dims) averaged over the scene's
// actors, then over the scenes.
#pragma once

#include <torch/types.h>

#include "jp/core/status.h"
#include "jp/data/scene_targets.h"
#include "jp/losses/simpl_loss.h"
#include "jp/models/model_output.h"

namespace jp::losses {

struct SceneLossOptions {
  double lambda_reg = 1.0;  // weight of the scene regression
  double lambda_cls = 0.1;  // weight of the scene classification (cross-entropy)
  bool scored_only = false;  // train on the scored actors only (focal + category 2), the ones the
                             // multi-world metrics judge; default: every actor (TRAIN_MASK). Also
                             // narrows SIMPL's loss (training_loss.h)

  Status validate() const;
};

// Per scene and mode: the masked mean SmoothL1 regression [B, K] and whether the scene has any
// valid step [B] bool. trajectories [sum N_a, K, T, 2] actor frames.
struct SceneRegression {
  torch::Tensor per_mode;  // [B, K]
  torch::Tensor valid;     // [B] bool
};
SceneRegression scene_regression(const torch::Tensor& trajectories,
                                 const data::SceneTargets& targets, bool scored_only = false);
// The actors a scene-level loss regresses: TRAIN_MASK, and with scored_only the scored ones. [M]
torch::Tensor loss_actor_mask(const data::SceneTargets& targets, bool scored_only);

// Needs output.scene_logits. cls_loss / reg_loss hold the weighted terms; yaw_loss, kl_loss = 0;
// num_actors counts the actors with a valid step.
LossTerms scene_loss(const models::ModelOutput& output, const data::SceneTargets& targets,
                     const SceneLossOptions& options = {});

// Needs output.kl (a posterior forward) and K = 1 trajectories.
LossTerms elbo_loss(const models::ModelOutput& output, const data::SceneTargets& targets,
                    double beta, bool scored_only = false);

}  // namespace jp::losses
