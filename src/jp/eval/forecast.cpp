#include "jp/eval/forecast.h"

#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_set>
#include <utility>

#include "jp/core/check.h"
#include "jp/eval/number_text.h"

namespace jp::eval {

std::span<const double> Forecast::trajectory(int world_idx, int actor_idx) const {
  JP_CHECK(world_idx >= 0 && world_idx < num_worlds, "world index ", world_idx, " of ", num_worlds);
  JP_CHECK(actor_idx >= 0 && actor_idx < num_actors(), "actor index ", actor_idx);
  const size_t stride = static_cast<size_t>(num_steps) * 2;
  const size_t offset = (static_cast<size_t>(world_idx) * num_actors() + actor_idx) * stride;
  JP_CHECK(offset + stride <= pred_W.size(), "pred_W holds ", pred_W.size(), " values");
  return {pred_W.data() + offset, stride};
}

std::span<double> Forecast::trajectory(int world_idx, int actor_idx) {
  const std::span<const double> view = std::as_const(*this).trajectory(world_idx, actor_idx);
  return {pred_W.data() + (view.data() - pred_W.data()), view.size()};
}

std::span<const double> Forecast::gt_trajectory(int actor_idx) const {
  JP_CHECK(gt.has_value(), "forecast ", scenario_id, " has no ground truth");
  JP_CHECK(actor_idx >= 0 && actor_idx < num_actors(), "actor index ", actor_idx);
  const size_t stride = static_cast<size_t>(num_steps) * 2;
  JP_CHECK((actor_idx + 1) * stride <= gt->positions_W.size(), "gt holds too few values");
  return {gt->positions_W.data() + actor_idx * stride, stride};
}

std::span<const uint8_t> Forecast::gt_valid(int actor_idx) const {
  JP_CHECK(gt.has_value(), "forecast ", scenario_id, " has no ground truth");
  JP_CHECK(actor_idx >= 0 && actor_idx < num_actors(), "actor index ", actor_idx);
  const size_t stride = static_cast<size_t>(num_steps);
  JP_CHECK((actor_idx + 1) * stride <= gt->valid.size(), "gt validity holds too few values");
  return {gt->valid.data() + actor_idx * stride, stride};
}

Forecast make_forecast(std::string scenario_id, std::vector<std::string> track_ids, int num_worlds,
                       int num_steps, bool with_gt) {
  JP_CHECK(num_worlds >= 1 && num_steps >= 1, "K = ", num_worlds, ", T = ", num_steps);
  Forecast forecast;
  forecast.scenario_id = std::move(scenario_id);
  forecast.track_ids = std::move(track_ids);
  forecast.num_worlds = num_worlds;
  forecast.num_steps = num_steps;
  const size_t num_actors = forecast.track_ids.size();
  forecast.pred_W.assign(static_cast<size_t>(num_worlds) * num_actors * num_steps * 2, 0.0);
  forecast.probs.assign(num_worlds, 1.0 / num_worlds);
  if (with_gt) {
    GroundTruth gt;
    gt.positions_W.assign(num_actors * num_steps * 2, 0.0);
    gt.valid.assign(num_actors * num_steps, 1);
    forecast.gt = std::move(gt);
  }
  return forecast;
}

std::vector<av2::ScenarioSubmission> to_submission(std::span<const Forecast> forecasts) {
  std::vector<av2::ScenarioSubmission> out;
  out.reserve(forecasts.size());
  for (const Forecast& f : forecasts) {
    JP_CHECK(f.num_steps == av2::kNumFutureSteps, "scenario ", f.scenario_id, ": T = ", f.num_steps,
             ", submissions need ", av2::kNumFutureSteps);
    out.push_back(av2::ScenarioSubmission{f.scenario_id, f.track_ids, f.probs, f.pred_W});
  }
  return out;
}

bool probabilities_sum_to_one(std::span<const double> probs) {
  double sum = 0.0;
  for (const double p : probs) sum += p;
  return std::abs(1.0 - sum) <= 1e-8 + 1e-5 * std::abs(sum);
}

Status validate(const Forecast& forecast, const ForecastChecks& checks) {
  const std::string where = "scenario '" + forecast.scenario_id + "'";
  if (forecast.scenario_id.empty()) return Error{"forecast: empty scenario_id"};
  const int num_actors = forecast.num_actors();
  if (num_actors == 0) return Error{where + ": no track ids"};
  std::unordered_set<std::string> seen;
  for (const std::string& id : forecast.track_ids) {
    if (id.empty()) return Error{where + ": empty track id"};
    if (!seen.insert(id).second) return Error{where + ": duplicate track id '" + id + "'"};
  }
  if (forecast.num_worlds < 1) return Error{where + ": no worlds (K = 0)"};
  if (checks.num_worlds && forecast.num_worlds != *checks.num_worlds) {
    return Error{where + ": expected K = " + std::to_string(*checks.num_worlds) + " worlds, got " +
                 std::to_string(forecast.num_worlds)};
  }
  if (forecast.num_steps != checks.num_steps) {
    return Error{where + ": expected T = " + std::to_string(checks.num_steps) + " steps, got " +
                 std::to_string(forecast.num_steps)};
  }
  const size_t expected_pred =
      static_cast<size_t>(forecast.num_worlds) * num_actors * forecast.num_steps * 2;
  if (forecast.pred_W.size() != expected_pred) {
    return Error{where + ": pred holds " + std::to_string(forecast.pred_W.size()) +
                 " values, expected K*A*T*2 = " + std::to_string(expected_pred)};
  }
  for (const double v : forecast.pred_W) {
    if (!std::isfinite(v)) return Error{where + ": non-finite predicted coordinate"};
    if (std::abs(v) > checks.max_abs_coordinate_m) {
      return Error{where + ": predicted coordinate " + number_text(v) + " out of bounds"};
    }
  }
  if (forecast.probs.size() != static_cast<size_t>(forecast.num_worlds)) {
    return Error{where + ": " + std::to_string(forecast.probs.size()) +
                 " probabilities for K = " + std::to_string(forecast.num_worlds) + " worlds"};
  }
  for (const double p : forecast.probs) {
    if (!std::isfinite(p) || p < 0.0 || p > 1.0) {
      return Error{where + ": probability " + number_text(p) + " outside [0, 1]"};
    }
  }
  if (!probabilities_sum_to_one(forecast.probs)) {
    double sum = 0.0;
    for (const double p : forecast.probs) sum += p;
    return Error{where + ": probabilities sum to " + number_text(sum) + ", not 1"};
  }
  if (!forecast.gt) {
    if (checks.require_gt) return Error{where + ": no ground truth"};
    return Status::ok();
  }
  const size_t expected_gt = static_cast<size_t>(num_actors) * forecast.num_steps;
  if (forecast.gt->positions_W.size() != expected_gt * 2 ||
      forecast.gt->valid.size() != expected_gt) {
    return Error{where + ": ground truth is not [A][T][2] with A = " + std::to_string(num_actors) +
                 ", T = " + std::to_string(forecast.num_steps)};
  }
  for (size_t i = 0; i < expected_gt; ++i) {
    if (forecast.gt->valid[i] > 1) return Error{where + ": ground-truth validity not 0/1"};
    if (!forecast.gt->valid[i]) continue;
    for (int c = 0; c < 2; ++c) {
      const double v = forecast.gt->positions_W[2 * i + c];
      if (!std::isfinite(v)) return Error{where + ": non-finite ground-truth coordinate"};
      if (std::abs(v) > checks.max_abs_coordinate_m) {
        return Error{where + ": ground-truth coordinate " + number_text(v) + " out of bounds"};
      }
    }
  }
  return Status::ok();
}

double world_spread(const Forecast& forecast) {
  if (forecast.num_worlds < 2 || forecast.num_actors() == 0 || forecast.num_steps < 1) return 0.0;
  const int last = forecast.num_steps - 1;
  double sum = 0.0;
  int64_t pairs = 0;
  for (int a = 0; a < forecast.num_actors(); ++a) {
    for (int i = 0; i < forecast.num_worlds; ++i) {
      const auto p = forecast.trajectory(i, a);
      for (int j = i + 1; j < forecast.num_worlds; ++j) {
        const auto q = forecast.trajectory(j, a);
        sum += std::hypot(p[2 * last] - q[2 * last], p[2 * last + 1] - q[2 * last + 1]);
        ++pairs;
      }
    }
  }
  return sum / static_cast<double>(pairs);
}

}  // namespace jp::eval
