#include "jp/train/simpl_evaluator.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "jp/core/check.h"

namespace jp::train {

namespace {

struct FocalScores {
  double ade = 0, fde = 0, mr = 0, brier = 0;
};

// traj [K, T, 2] and probs [K] of one actor (float64 host copies), gt [T, 2].
FocalScores score(const double* traj, const double* probs, const double* gt, int64_t modes,
                  int64_t steps, int64_t k, double miss_threshold) {
  std::vector<int64_t> order(static_cast<size_t>(modes));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int64_t a, int64_t b) { return probs[a] > probs[b]; });
  const int64_t kept = std::min(k, modes);
  double prob_sum = 0;
  for (int64_t i = 0; i < kept; ++i) prob_sum += probs[order[static_cast<size_t>(i)]];
  FocalScores best;
  int64_t best_mode = -1;
  for (int64_t i = 0; i < kept; ++i) {
    const int64_t m = order[static_cast<size_t>(i)];
    const double* p = traj + m * steps * 2;
    const double dx = p[(steps - 1) * 2] - gt[(steps - 1) * 2];
    const double dy = p[(steps - 1) * 2 + 1] - gt[(steps - 1) * 2 + 1];
    const double fde = std::sqrt(dx * dx + dy * dy);
    if (best_mode < 0 || fde < best.fde) {  // first mode wins ties
      best_mode = m;
      best.fde = fde;
      best.brier = probs[m] / prob_sum;  // renormalised probability, for now
    }
  }
  const double* p = traj + best_mode * steps * 2;
  double ade = 0;
  for (int64_t t = 0; t < steps; ++t) {
    const double dx = p[t * 2] - gt[t * 2], dy = p[t * 2 + 1] - gt[t * 2 + 1];
    ade += std::sqrt(dx * dx + dy * dy);
  }
  best.ade = ade / static_cast<double>(steps);
  best.mr = best.fde > miss_threshold ? 1.0 : 0.0;
  const double p_best = best.brier;
  best.brier = best.fde + (1.0 - p_best) * (1.0 - p_best);
  return best;
}

}  // namespace

SimplEvalMetrics evaluate_simpl(const models::ModelOutput& output,
                                const data::SceneTargets& targets,
                                const SimplEvaluatorOptions& options) {
  JP_CHECK(output.batch_size() == targets.batch_size(), "evaluate_simpl: ", output.batch_size(),
           " output scenes vs ", targets.batch_size(), " target scenes");
  SimplEvalMetrics metrics;
  const int64_t steps = output.trajectories.size(2);
  if (targets.pos_fut.size(1) != steps || steps == 0) return metrics;  // no future: nothing to score
  const auto traj = output.trajectories.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  const auto probs = output.probs.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  const auto gt = targets.pos_fut.to(torch::kCPU, torch::kFloat64).contiguous();
  const int64_t modes = traj.size(1);
  double sums[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  int64_t row = 0;
  for (int64_t b = 0; b < output.batch_size(); ++b) {
    const int64_t focal = row;
    row += output.num_actors[static_cast<size_t>(b)];
    const double* t = traj.data_ptr<double>() + focal * modes * steps * 2;
    const double* p = probs.data_ptr<double>() + focal * modes;
    const double* g = gt.data_ptr<double>() + focal * steps * 2;
    const auto one = score(t, p, g, modes, steps, 1, options.miss_threshold_m);
    const auto many = score(t, p, g, modes, steps, options.k, options.miss_threshold_m);
    const double v[8] = {one.ade, one.fde, one.mr, one.brier, many.ade, many.fde, many.mr, many.brier};
    for (int i = 0; i < 8; ++i) sums[i] += v[i];
    ++metrics.num_scenes;
  }
  if (metrics.num_scenes == 0) return metrics;
  const double n = static_cast<double>(metrics.num_scenes);
  metrics.minade_1 = sums[0] / n;
  metrics.minfde_1 = sums[1] / n;
  metrics.mr_1 = sums[2] / n;
  metrics.brier_fde_1 = sums[3] / n;
  metrics.minade_k = sums[4] / n;
  metrics.minfde_k = sums[5] / n;
  metrics.mr_k = sums[6] / n;
  metrics.brier_fde_k = sums[7] / n;
  return metrics;
}

}  // namespace jp::train
