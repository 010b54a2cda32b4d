#include "jp/losses/scene_loss.h"

#include <torch/nn/functional/loss.h>
#include <torch/torch.h>

#include "jp/core/check.h"

namespace jp::losses {

namespace F = torch::nn::functional;

Status SceneLossOptions::validate() const {
  if (!(lambda_reg >= 0)) return Error("loss.lambda_reg must be >= 0");
  if (!(lambda_cls >= 0)) return Error("loss.lambda_cls must be >= 0");
  return {};
}

namespace {

void check_shapes(const models::ModelOutput& output, const data::SceneTargets& targets,
                  const char* who) {
  JP_CHECK(output.trajectories.defined(), who, ": output without trajectories");
  JP_CHECK(output.trajectories.size(0) == targets.pos_fut.size(0), who, ": ",
           output.trajectories.size(0), " predicted actors but ", targets.pos_fut.size(0),
           " target actors");
  JP_CHECK(output.trajectories.size(2) == targets.pos_fut.size(1), who, ": horizon ",
           output.trajectories.size(2), " vs ground truth ", targets.pos_fut.size(1));
  JP_CHECK(targets.num_actors.size() == output.num_actors.size(), who,
           ": output and targets have different scene counts");
}

}  // namespace

torch::Tensor loss_actor_mask(const data::SceneTargets& targets, bool scored_only) {
  if (!scored_only) return targets.train_mask;
  std::vector<uint8_t> scored(static_cast<size_t>(targets.train_mask.size(0)), 0);
  int64_t offset = 0;
  for (size_t b = 0; b < targets.num_actors.size(); ++b) {
    if (b < targets.scored_actor_indices.size()) {
      for (const int64_t i : targets.scored_actor_indices[b]) {
        if (i >= 0 && i < targets.num_actors[b]) scored[static_cast<size_t>(offset + i)] = 1;
      }
    }
    offset += targets.num_actors[b];
  }
  auto mask = torch::from_blob(scored.data(), {static_cast<int64_t>(scored.size())}, torch::kUInt8)
                  .to(torch::kBool)
                  .to(targets.train_mask.device());
  return mask & targets.train_mask;
}

SceneRegression scene_regression(const torch::Tensor& trajectories,
                                 const data::SceneTargets& targets, bool scored_only) {
  const int64_t scenes = static_cast<int64_t>(targets.num_actors.size());
  const int64_t modes = trajectories.size(1);
  // Valid (actor, step) pairs: the step exists and the actor is trained on.
  auto mask = (targets.has_fut & loss_actor_mask(targets, scored_only).unsqueeze(1))
                  .to(trajectories.scalar_type());
  auto gt = targets.pos_fut.unsqueeze(1).expand_as(trajectories);
  auto l1 = F::smooth_l1_loss(trajectories, gt, F::SmoothL1LossFuncOptions().reduction(torch::kNone))
                .sum(-1);                                            // [M, K, T]
  auto per_actor = (l1 * mask.unsqueeze(1)).sum(-1);                 // [M, K]
  const auto scene_of_row = models::scene_index_of_rows(targets.num_actors, trajectories.device());
  auto sums = torch::zeros({scenes, modes}, trajectories.options()).index_add(0, scene_of_row, per_actor);
  auto counts = torch::zeros({scenes}, trajectories.options()).index_add(0, scene_of_row, mask.sum(1));
  SceneRegression out;
  out.valid = counts > 0;
  out.per_mode = sums / counts.clamp_min(1.0).unsqueeze(1);
  return out;
}

LossTerms scene_loss(const models::ModelOutput& output, const data::SceneTargets& targets,
                     const SceneLossOptions& options) {
  check_shapes(output, targets, "scene_loss");
  JP_CHECK(output.scene_logits.defined() &&
               output.scene_logits.size(1) == output.trajectories.size(1),
           "scene_loss: the output has no [B, K] scene logits");
  const auto zero = torch::zeros({}, output.trajectories.options());
  LossTerms terms;
  terms.yaw_loss = zero;
  terms.kl_loss = zero;
  terms.num_actors = ((targets.has_fut.any(1)) & targets.train_mask).sum().item<int64_t>();
  const auto reg = scene_regression(output.trajectories, targets, options.scored_only);
  const auto rows = reg.valid.nonzero().squeeze(1);
  if (rows.numel() == 0) {
    terms.cls_loss = zero;
    terms.reg_loss = zero;
    terms.loss = (output.trajectories.sum() + output.scene_logits.sum()) * 0.0;
    return terms;
  }
  const auto per_mode = reg.per_mode.index_select(0, rows);  // [S, K]
  const auto best = per_mode.detach().argmin(1);            // k*
  const auto reg_best = per_mode.gather(1, best.unsqueeze(1)).squeeze(1);
  terms.reg_loss = reg_best.mean() * options.lambda_reg;
  const auto logits = output.scene_logits.index_select(0, rows);
  terms.cls_loss = F::cross_entropy(logits, best) * options.lambda_cls;
  terms.loss = terms.reg_loss + terms.cls_loss;
  return terms;
}

LossTerms elbo_loss(const models::ModelOutput& output, const data::SceneTargets& targets,
                    double beta, bool scored_only) {
  check_shapes(output, targets, "elbo_loss");
  JP_CHECK(output.kl.defined(), "elbo_loss: the output has no KL (run the model with targets)");
  JP_CHECK(output.trajectories.size(1) == 1, "elbo_loss: expects one decoded mode, got ",
           output.trajectories.size(1));
  const auto zero = torch::zeros({}, output.trajectories.options());
  LossTerms terms;
  terms.cls_loss = zero;
  terms.yaw_loss = zero;
  terms.num_actors = ((targets.has_fut.any(1)) & targets.train_mask).sum().item<int64_t>();
  const auto reg = scene_regression(output.trajectories, targets, scored_only);
  const auto rows = reg.valid.nonzero().squeeze(1);
  terms.reg_loss = rows.numel() > 0 ? reg.per_mode.index_select(0, rows).squeeze(1).mean()
                                    : output.trajectories.sum() * 0.0;
  terms.kl_loss = models::scene_mean(output.kl, output.num_actors).mean() * beta;
  terms.loss = terms.reg_loss + terms.kl_loss;
  return terms;
}

}  // namespace jp::losses
