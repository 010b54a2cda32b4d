#include "jp/losses/simpl_loss.h"

#include <torch/nn/functional/distance.h>
#include <torch/nn/functional/loss.h>
#include <torch/torch.h>

#include "jp/core/check.h"

namespace jp::losses {

namespace F = torch::nn::functional;

Status SimplLossOptions::validate() const {
  if (!(cls_coef >= 0)) return Error("loss.cls_coef must be >= 0");
  if (!(reg_coef >= 0)) return Error("loss.reg_coef must be >= 0");
  if (!(yaw_coef >= 0)) return Error("loss.yaw_coef must be >= 0");
  if (!(margin >= 0)) return Error("loss.margin must be >= 0");
  if (!(cls_th_m > 0)) return Error("loss.cls_th_m must be > 0");
  if (!(cls_ignore_m >= 0)) return Error("loss.cls_ignore_m must be >= 0");
  return {};
}

namespace {

// `last = has + 0.1 * arange(T) / T; (max_last, last_idx) = max over t` (§4.1): the index of the
// last valid step, and whether the actor has a valid step at index >= 1.
std::pair<torch::Tensor, torch::Tensor> last_valid_step(const torch::Tensor& has_fut) {
  const int64_t steps = has_fut.size(1);
  const auto ramp = torch::arange(steps, has_fut.options().dtype(torch::kFloat32)) * 0.1 /
                    static_cast<double>(steps);
  const auto last = has_fut.to(torch::kFloat32) + ramp;
  auto [max_last, last_idx] = last.max(1);
  return {last_idx, max_last > 1.0};
}

// ||reg[m, k, last_idx_m] - gt[m, last_idx_m]||_2: [M, K].
torch::Tensor endpoint_distances(const torch::Tensor& trajectories, const torch::Tensor& pos_fut,
                                 const torch::Tensor& last_idx) {
  const int64_t modes = trajectories.size(1);
  const auto idx_k = last_idx.view({-1, 1, 1, 1}).expand({-1, modes, 1, 2});
  const auto pred_end = trajectories.gather(2, idx_k).squeeze(2);                 // [M, K, 2]
  const auto gt_end = pos_fut.gather(1, last_idx.view({-1, 1, 1}).expand({-1, 1, 2}));  // [M,1,2]
  return (pred_end - gt_end).norm(2, -1);
}

}  // namespace

torch::Tensor best_mode_at_last_valid_step(const torch::Tensor& trajectories,
                                           const torch::Tensor& pos_fut,
                                           const torch::Tensor& has_fut) {
  if (trajectories.size(0) == 0) return torch::zeros({0}, pos_fut.options().dtype(torch::kLong));
  auto [last_idx, valid] = last_valid_step(has_fut);
  const auto dist = endpoint_distances(trajectories.detach(), pos_fut, last_idx);
  return dist.argmin(1);
}

LossTerms simpl_loss(const models::ModelOutput& output, const data::SceneTargets& targets,
                     const SimplLossOptions& options) {
  const auto& reg_all = output.trajectories;  // [M, K, T, 2]
  JP_CHECK(reg_all.defined() && output.probs.defined(), "simpl_loss: output without trajectories");
  JP_CHECK(reg_all.size(0) == targets.pos_fut.size(0), "simpl_loss: ", reg_all.size(0),
           " predicted actors but ", targets.pos_fut.size(0), " target actors");
  JP_CHECK(reg_all.size(2) == targets.pos_fut.size(1), "simpl_loss: horizon ", reg_all.size(2),
           " vs ground truth ", targets.pos_fut.size(1));
  const auto zero = torch::zeros({}, reg_all.options());

  // §4.1: TRAIN_MASK selects the actors (all ones in the reference), then the valid ones.
  auto [last_idx_all, valid_all] = last_valid_step(targets.has_fut);
  auto keep = valid_all & targets.train_mask;
  const auto rows = keep.nonzero().squeeze(1);
  LossTerms terms;
  terms.kl_loss = zero;
  terms.num_actors = rows.size(0);
  if (terms.num_actors == 0) {
    // Nothing to learn from; a zero that still connects to the graph keeps backward() valid.
    terms.cls_loss = zero;
    terms.reg_loss = zero;
    terms.yaw_loss = zero;
    terms.loss = (reg_all.sum() + output.probs.sum()) * 0.0;
    return terms;
  }
  const auto reg = reg_all.index_select(0, rows);
  const auto prob = output.probs.index_select(0, rows);
  const auto gt = targets.pos_fut.index_select(0, rows);
  const auto has = targets.has_fut.index_select(0, rows);
  const auto last_idx = last_idx_all.index_select(0, rows);

  // §4.2 winner-takes-all at the last valid step.
  const auto dist = endpoint_distances(reg.detach(), gt, last_idx);  // [M, K]
  auto [min_dist, best] = dist.min(1);
  const auto arange_m = torch::arange(reg.size(0), rows.options());

  // §4.3 max-margin classification on the probabilities.
  const auto p_best = prob.index({arange_m, best}).unsqueeze(1);  // [M, 1]
  const auto mgn = p_best - prob;                                 // [M, K]
  const auto eligible = (min_dist < options.cls_th_m).unsqueeze(1) &
                        ((dist - min_dist.unsqueeze(1)) > options.cls_ignore_m);
  const auto active = eligible & (mgn < options.margin);
  const auto mgn_active = mgn.masked_select(active);
  const double n_active = static_cast<double>(mgn_active.numel());
  const auto cls = (options.margin * n_active - mgn_active.sum()) / (n_active + 1e-10);
  terms.cls_loss = cls * options.cls_coef;

  // §4.4 SmoothL1 (beta 1, sum) over the best mode's valid steps / number of valid steps.
  const auto reg_best = reg.index({arange_m, best});  // [M, T, 2]
  const auto has_mask = has.unsqueeze(2).expand_as(reg_best);
  const auto pred_valid = reg_best.masked_select(has_mask);
  const auto gt_valid = gt.masked_select(has_mask);
  const double n_steps = static_cast<double>(has.sum().item<int64_t>());
  const auto reg_sum =
      F::smooth_l1_loss(pred_valid, gt_valid, F::SmoothL1LossFuncOptions().reduction(torch::kSum));
  terms.reg_loss = reg_sum / (n_steps + 1e-10) * options.reg_coef;

  // §4.5 yaw: 1 - cosine similarity of the best mode's velocity and the GT heading, halved,
  // averaged over the valid steps of yaw-eligible actors.
  terms.yaw_loss = zero;
  if (options.yaw_loss && output.velocities.defined()) {
    const auto yaw_rows = targets.yaw_loss_mask.index_select(0, rows);
    const auto vel_best = output.velocities.index_select(0, rows).index({arange_m, best});
    const auto ang = targets.ang_fut.index_select(0, rows);  // (cos h, sin h)
    const auto step_mask = has & yaw_rows.unsqueeze(1);      // [M, T]
    if (step_mask.any().item<bool>()) {
      const auto sel = step_mask.nonzero();
      const auto v = vel_best.index({sel.select(1, 0), sel.select(1, 1)});  // [S, 2]
      const auto h = ang.index({sel.select(1, 0), sel.select(1, 1)});
      const auto cos_sim = F::cosine_similarity(v, h, F::CosineSimilarityFuncOptions().dim(-1).eps(1e-8));
      terms.yaw_loss = ((1.0 - cos_sim) / 2.0).mean() * options.yaw_coef;
    }
  }
  terms.loss = terms.cls_loss + terms.reg_loss + terms.yaw_loss;
  return terms;
}

}  // namespace jp::losses
