#include "jp/losses/training_loss.h"

namespace jp::losses {

std::optional<LossKind> parse_loss_kind(std::string_view text) {
  if (text == "simpl") return LossKind::kSimpl;
  if (text == "scene") return LossKind::kScene;
  if (text == "elbo") return LossKind::kElbo;
  return std::nullopt;
}

const char* to_string(LossKind kind) {
  switch (kind) {
    case LossKind::kSimpl: return "simpl";
    case LossKind::kScene: return "scene";
    case LossKind::kElbo: return "elbo";
  }
  return "?";
}

Status LossSettings::validate() const {
  JP_RETURN_IF_ERROR(simpl.validate());
  JP_RETURN_IF_ERROR(scene.validate());
  if (!(beta >= 0)) return Error("loss.beta must be >= 0");
  return {};
}

LossTerms training_loss(const models::ModelOutput& output, const data::SceneTargets& targets,
                        const LossSettings& settings) {
  switch (settings.kind) {
    case LossKind::kSimpl: {
      if (!settings.scene.scored_only) return simpl_loss(output, targets, settings.simpl);
      // SIMPL's loss on the scored actors only: its TRAIN_MASK narrowed to them.
      data::SceneTargets scored = targets;
      scored.train_mask = loss_actor_mask(targets, true);
      return simpl_loss(output, scored, settings.simpl);
    }
    case LossKind::kScene: return scene_loss(output, targets, settings.scene);
    case LossKind::kElbo: return elbo_loss(output, targets, settings.beta, settings.scene.scored_only);
  }
  return simpl_loss(output, targets, settings.simpl);
}

}  // namespace jp::losses
