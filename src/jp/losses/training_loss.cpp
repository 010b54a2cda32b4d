#include "jp/losses/training_loss.h"

namespace jp::losses {

void LossConfig::register_fields(ConfigRegistry& r) {
  models::register_loss_kind(r, &kind);
  r.add("loss.lambda_reg", "scene loss: regression weight", &scene.lambda_reg).at_least(0.0);
  r.add("loss.lambda_cls", "scene loss: classification weight", &scene.lambda_cls).at_least(0.0);
  r.add("loss.beta", "ELBO: weight of the KL term", &beta).at_least(0.0);
  r.add("loss.scored_only",
        "train on the scored actors only (every loss: SIMPL's TRAIN_MASK, the scene regression, "
        "the ELBO)",
        &scene.scored_only);
  r.add("loss.cls_coef", "classification weight", &simpl.cls_coef).at_least(0.0);
  r.add("loss.reg_coef", "regression weight", &simpl.reg_coef).at_least(0.0);
  r.add("loss.yaw_coef", "yaw weight", &simpl.yaw_coef).at_least(0.0);
  r.add("loss.margin", "classification hinge margin", &simpl.margin).at_least(0.0);
  r.add("loss.cls_th_m", "no classification when the best mode misses by this", &simpl.cls_th_m)
      .greater_than(0.0);
  r.add("loss.cls_ignore_m", "modes this close to the best are not pushed down",
        &simpl.cls_ignore_m)
      .at_least(0.0);
  r.add("loss.yaw_loss", "add the yaw term", &simpl.yaw_loss);
}

Status LossConfig::validate() const {
  LossConfig copy = *this;
  ConfigRegistry registry;
  copy.register_fields(registry);
  JP_RETURN_IF_ERROR(registry.validate());
  JP_RETURN_IF_ERROR(simpl.validate());
  JP_RETURN_IF_ERROR(scene.validate());
  return {};
}

LossTerms training_loss(const models::ModelOutput& output, const data::SceneTargets& targets,
                        const LossConfig& settings) {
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
