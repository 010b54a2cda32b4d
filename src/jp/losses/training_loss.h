// The loss a training run optimises, chosen by configuration (`loss.kind`).
#pragma once

#include <optional>
#include <string_view>

#include "jp/core/config_registry.h"
#include "jp/core/status.h"
#include "jp/losses/scene_loss.h"
#include "jp/losses/simpl_loss.h"
#include "jp/models/model_config.h"

namespace jp::losses {

// The enum and its spellings live with the model configuration (models/model_config.h), which
// needs it to know what a trained model's modes are.
using models::LossKind;
using models::parse_loss_kind;
using models::to_string;

// The loss section of a run configuration (`loss.*` keys).
struct LossConfig {
  LossKind kind = LossKind::kSimpl;
  SimplLossOptions simpl;  // kSimpl
  SceneLossOptions scene;  // kScene; scene.scored_only narrows every kind
  double beta = 0.05;      // kElbo: weight of the KL term

  // Registers every `loss.*` key with its checks (pointers into *this).
  void register_fields(ConfigRegistry& registry);
  Status validate() const;
};

LossTerms training_loss(const models::ModelOutput& output, const data::SceneTargets& targets,
                        const LossConfig& settings);

}  // namespace jp::losses
