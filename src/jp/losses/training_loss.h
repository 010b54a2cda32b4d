// The loss a training run optimises, chosen by configuration (`loss.kind`).
#pragma once

#include <optional>
#include <string_view>

#include "jp/core/status.h"
#include "jp/losses/scene_loss.h"
#include "jp/losses/simpl_loss.h"

namespace jp::losses {

enum class LossKind {
  kSimpl,  // SIMPL's marginal WTA loss (model (1); worlds by recombination)
  kScene,  // scene-level WTA loss (models (2)-(4); worlds = the scene modes)
  kElbo,   // the CVAE's ELBO (models (5), (6))
};
std::optional<LossKind> parse_loss_kind(std::string_view text);  // simpl | scene | elbo
const char* to_string(LossKind kind);

struct LossSettings {
  LossKind kind = LossKind::kSimpl;
  SimplLossOptions simpl;
  SceneLossOptions scene;
  double beta = 0.05;  // ELBO weight of the KL term

  Status validate() const;
};

LossTerms training_loss(const models::ModelOutput& output, const data::SceneTargets& targets,
                        const LossSettings& settings);

}  // namespace jp::losses
