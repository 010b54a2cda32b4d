#include "jp/eval/metrics.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "jp/core/check.h"

namespace jp::eval {

namespace {

// numpy's pairwise summation (the order np.mean uses along a contiguous axis), so that ADE is
// summed as av2's compute_ade sums it; any order is within the 1e-9 golden tolerance.
double pairwise_sum(const double* values, size_t n) {
  if (n < 8) {
    double sum = 0.0;
    for (size_t i = 0; i < n; ++i) sum += values[i];
    return sum;
  }
  if (n <= 128) {
    std::array<double, 8> r;
    for (size_t j = 0; j < 8; ++j) r[j] = values[j];
    size_t i = 8;
    for (; i < n - (n % 8); i += 8) {
      for (size_t j = 0; j < 8; ++j) r[j] += values[i + j];
    }
    double sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) sum += values[i];
    return sum;
  }
  size_t half = n / 2;
  half -= half % 8;
  return pairwise_sum(values, half) + pairwise_sum(values + half, n - half);
}

// First index of the minimum (numpy.argmin semantics on ties).
int argmin(std::span<const double> values) {
  int best = 0;
  for (size_t i = 1; i < values.size(); ++i) {
    if (values[i] < values[best]) best = static_cast<int>(i);
  }
  return best;
}

double brier_term(double probability) { return (1.0 - probability) * (1.0 - probability); }

}  // namespace

void displacement_errors(std::span<const double> trajectories_W, int num_trajectories,
                         std::span<const double> gt_W, std::span<const uint8_t> valid,
                         std::span<double> ade, std::span<double> fde) {
  const size_t num_steps = valid.size();
  JP_CHECK(num_trajectories >= 1, "no trajectories");
  JP_CHECK(gt_W.size() == 2 * num_steps, "gt is not [T, 2]");
  JP_CHECK(trajectories_W.size() == static_cast<size_t>(num_trajectories) * 2 * num_steps,
           "trajectories are not [K, T, 2]");
  JP_CHECK(ade.size() == static_cast<size_t>(num_trajectories) &&
               fde.size() == static_cast<size_t>(num_trajectories),
           "ade/fde are not [K]");
  int last_valid = -1;
  size_t num_valid = 0;
  for (size_t step_idx = 0; step_idx < num_steps; ++step_idx) {
    if (valid[step_idx]) {
      last_valid = static_cast<int>(step_idx);
      ++num_valid;
    }
  }
  JP_CHECK(last_valid >= 0, "actor has no valid ground-truth step");
  std::array<double, 1024> stack_buffer;
  std::vector<double> heap_buffer;
  double* errors = stack_buffer.data();
  if (num_valid > stack_buffer.size()) {
    heap_buffer.resize(num_valid);
    errors = heap_buffer.data();
  }
  for (int traj_idx = 0; traj_idx < num_trajectories; ++traj_idx) {
    const double* p = trajectories_W.data() + static_cast<size_t>(traj_idx) * 2 * num_steps;
    size_t count = 0;
    for (size_t step_idx = 0; step_idx < num_steps; ++step_idx) {
      if (!valid[step_idx]) continue;
      const double dx = p[2 * step_idx] - gt_W[2 * step_idx];
      const double dy = p[2 * step_idx + 1] - gt_W[2 * step_idx + 1];
      // np.linalg.norm over (x, y): sqrt of the sum of squares.
      errors[count++] = std::sqrt(dx * dx + dy * dy);
    }
    ade[traj_idx] = pairwise_sum(errors, count) / static_cast<double>(count);
    fde[traj_idx] = errors[count - 1];  // the last valid step (index 59 for complete futures)
  }
}

std::vector<uint8_t> world_collisions(const Forecast& forecast, double threshold_m) {
  const int num_actors = forecast.num_actors();
  const int num_worlds = forecast.num_worlds;
  const int num_steps = forecast.num_steps;
  std::vector<uint8_t> collisions(static_cast<size_t>(num_actors) * num_worlds, 0);
  // A cheap squared-distance prefilter, then av2's exact test norm < threshold (comparing
  // squared values alone can differ from it in the last bit).
  const double loose_sq = threshold_m * threshold_m * (1.0 + 1e-9);
  for (int world_idx = 0; world_idx < num_worlds; ++world_idx) {
    for (int a = 0; a < num_actors; ++a) {
      const std::span<const double> pa = forecast.trajectory(world_idx, a);
      for (int b = a + 1; b < num_actors; ++b) {
        if (collisions[a * num_worlds + world_idx] && collisions[b * num_worlds + world_idx]) {
          continue;
        }
        const std::span<const double> pb = forecast.trajectory(world_idx, b);
        for (int step_idx = 0; step_idx < num_steps; ++step_idx) {
          const double dx = pa[2 * step_idx] - pb[2 * step_idx];
          const double dy = pa[2 * step_idx + 1] - pb[2 * step_idx + 1];
          const double d2 = dx * dx + dy * dy;
          if (d2 < loose_sq && std::sqrt(d2) < threshold_m) {
            collisions[a * num_worlds + world_idx] = 1;
            collisions[b * num_worlds + world_idx] = 1;
            break;
          }
        }
      }
    }
  }
  return collisions;
}

Expected<ScenarioMetrics> evaluate_scenario(const Forecast& forecast,
                                            const MetricOptions& options) {
  ForecastChecks checks;
  checks.num_steps = forecast.num_steps;
  checks.require_gt = true;
  JP_RETURN_IF_ERROR(validate(forecast, checks));
  const int num_actors = forecast.num_actors();
  const int num_worlds = forecast.num_worlds;
  const int num_steps = forecast.num_steps;

  ScenarioMetrics out;
  out.scenario_id = forecast.scenario_id;
  out.num_worlds = num_worlds;
  out.num_actors = num_actors;
  out.num_steps = num_steps;

  // Per actor: [K] ADE and FDE, for actors with at least one valid step.
  std::vector<double> ade(static_cast<size_t>(num_actors) * num_worlds, 0.0);
  std::vector<double> fde(static_cast<size_t>(num_actors) * num_worlds, 0.0);
  std::vector<uint8_t> evaluated(num_actors, 0);
  std::vector<double> actor_trajectories(static_cast<size_t>(num_worlds) * num_steps * 2);
  for (int actor_idx = 0; actor_idx < num_actors; ++actor_idx) {
    const std::span<const uint8_t> valid = forecast.gt_valid(actor_idx);
    const auto num_valid = std::count(valid.begin(), valid.end(), uint8_t{1});
    if (num_valid < num_steps) {
      if (options.require_complete_gt) {
        return Error{"scenario '" + forecast.scenario_id + "': track '" +
                     forecast.track_ids[actor_idx] + "' has " + std::to_string(num_valid) + " of " +
                     std::to_string(num_steps) + " ground-truth steps"};
      }
      ++out.num_incomplete_actors;
    }
    if (num_valid == 0) {
      ++out.num_actors_without_gt;
      continue;
    }
    evaluated[actor_idx] = 1;
    // Gather the actor's K trajectories into [K, T, 2] (the av2 per-actor layout).
    for (int world_idx = 0; world_idx < num_worlds; ++world_idx) {
      const std::span<const double> p = forecast.trajectory(world_idx, actor_idx);
      std::copy(p.begin(), p.end(), actor_trajectories.begin() + world_idx * num_steps * 2);
    }
    displacement_errors(actor_trajectories, num_worlds, forecast.gt_trajectory(actor_idx), valid,
                        std::span<double>(ade).subspan(actor_idx * num_worlds, num_worlds),
                        std::span<double>(fde).subspan(actor_idx * num_worlds, num_worlds));
  }

  // Single-agent: the focal actor (index 0) over its K modes (av2-spec.md §4.2).
  if (evaluated[0]) {
    SingleAgentMetrics single;
    single.ade.assign(ade.begin(), ade.begin() + num_worlds);
    single.fde.assign(fde.begin(), fde.begin() + num_worlds);
    single.best_mode = argmin(single.fde);
    single.min_fde = single.fde[single.best_mode];
    single.min_ade = single.ade[single.best_mode];
    single.miss = single.min_fde > options.miss_threshold_m ? 1.0 : 0.0;
    const double brier = brier_term(forecast.probs[single.best_mode]);
    single.brier_min_fde = single.min_fde + brier;
    single.brier_min_ade = single.min_ade + brier;
    single.min_ade_independent = *std::min_element(single.ade.begin(), single.ade.end());
    out.single = std::move(single);
  }

  // Multi-world (av2-spec.md §4.3): means over the evaluated actors, per world.
  const int num_evaluated = static_cast<int>(std::count(evaluated.begin(), evaluated.end(), 1));
  if (num_evaluated == 0) return out;
  MultiWorldMetrics multi;
  multi.num_actors = num_evaluated;
  multi.world_ade.assign(num_worlds, 0.0);
  multi.world_fde.assign(num_worlds, 0.0);
  multi.world_brier_fde.assign(num_worlds, 0.0);
  multi.world_misses.assign(static_cast<size_t>(num_actors) * num_worlds, 0);
  multi.world_collisions = world_collisions(forecast, options.collision_threshold_m);
  for (int actor_idx = 0; actor_idx < num_actors; ++actor_idx) {
    if (!evaluated[actor_idx]) continue;
    for (int world_idx = 0; world_idx < num_worlds; ++world_idx) {
      const size_t i = static_cast<size_t>(actor_idx) * num_worlds + world_idx;
      multi.world_ade[world_idx] += ade[i];
      multi.world_fde[world_idx] += fde[i];
      multi.world_misses[i] = fde[i] > options.miss_threshold_m ? 1 : 0;
    }
  }
  double min_colliding_fraction = std::numeric_limits<double>::infinity();
  for (int world_idx = 0; world_idx < num_worlds; ++world_idx) {
    multi.world_ade[world_idx] /= num_evaluated;
    multi.world_fde[world_idx] /= num_evaluated;
    // compute_world_brier_fde: mean over actors of (FDE + brier) = WFDE + brier.
    multi.world_brier_fde[world_idx] =
        multi.world_fde[world_idx] + brier_term(forecast.probs[world_idx]);
    int colliding = 0;
    for (int actor_idx = 0; actor_idx < num_actors; ++actor_idx) {
      if (evaluated[actor_idx])
        colliding += multi.world_collisions[actor_idx * num_worlds + world_idx];
    }
    min_colliding_fraction =
        std::min(min_colliding_fraction, static_cast<double>(colliding) / num_evaluated);
  }
  const int best = argmin(multi.world_fde);
  multi.best_world = best;
  multi.best_world_by_ade = argmin(multi.world_ade);
  multi.min_sfde = multi.world_fde[best];
  multi.min_sade = multi.world_ade[best];
  multi.brier_min_sfde = multi.world_brier_fde[best];
  for (int actor_idx = 0; actor_idx < num_actors; ++actor_idx) {
    if (!evaluated[actor_idx]) continue;
    multi.num_missed_actors += multi.world_misses[actor_idx * num_worlds + best];
    multi.num_collided_actors += multi.world_collisions[actor_idx * num_worlds + best];
  }
  multi.actor_mr = static_cast<double>(multi.num_missed_actors) / num_evaluated;
  multi.actor_cr = static_cast<double>(multi.num_collided_actors) / num_evaluated;
  multi.min_sade_independent = multi.world_ade[multi.best_world_by_ade];
  multi.brier_min_sfde_independent =
      *std::min_element(multi.world_brier_fde.begin(), multi.world_brier_fde.end());
  multi.actor_cr_min_over_worlds = min_colliding_fraction;
  out.multi = std::move(multi);
  return out;
}

void MetricAccumulator::add(const ScenarioMetrics& metrics) {
  AggregateMetrics& s = sums_;
  ++s.num_scenarios;
  s.num_incomplete_actors += metrics.num_incomplete_actors;
  s.num_actors_without_gt += metrics.num_actors_without_gt;
  if (metrics.multi) {
    const MultiWorldMetrics& m = *metrics.multi;
    ++s.num_multi_scenarios;
    s.num_actors += m.num_actors;
    s.num_missed_actors += m.num_missed_actors;
    s.num_collided_actors += m.num_collided_actors;
    s.min_sade += m.min_sade;
    s.min_sfde += m.min_sfde;
    s.brier_min_sfde += m.brier_min_sfde;
    s.actor_mr_scenario_mean += m.actor_mr;
    s.actor_cr_scenario_mean += m.actor_cr;
    s.min_sade_independent += m.min_sade_independent;
    s.brier_min_sfde_independent += m.brier_min_sfde_independent;
    s.actor_cr_min_over_worlds += m.actor_cr_min_over_worlds;
  }
  if (metrics.single) {
    const SingleAgentMetrics& m = *metrics.single;
    ++s.num_single_scenarios;
    s.min_ade += m.min_ade;
    s.min_fde += m.min_fde;
    s.miss_rate += m.miss;
    s.brier_min_fde += m.brier_min_fde;
    s.brier_min_ade += m.brier_min_ade;
    s.min_ade_independent += m.min_ade_independent;
  }
}

AggregateMetrics MetricAccumulator::result() const {
  AggregateMetrics r = sums_;
  if (r.num_multi_scenarios > 0) {
    const double n = r.num_multi_scenarios;
    r.min_sade /= n;
    r.min_sfde /= n;
    r.brier_min_sfde /= n;
    r.actor_mr_scenario_mean /= n;
    r.actor_cr_scenario_mean /= n;
    r.min_sade_independent /= n;
    r.brier_min_sfde_independent /= n;
    r.actor_cr_min_over_worlds /= n;
  }
  if (r.num_actors > 0) {
    r.actor_mr = static_cast<double>(r.num_missed_actors) / r.num_actors;
    r.actor_cr = static_cast<double>(r.num_collided_actors) / r.num_actors;
  }
  if (r.num_single_scenarios > 0) {
    const double n = r.num_single_scenarios;
    r.min_ade /= n;
    r.min_fde /= n;
    r.miss_rate /= n;
    r.brier_min_fde /= n;
    r.brier_min_ade /= n;
    r.min_ade_independent /= n;
  }
  return r;
}

Expected<EvaluationResult> evaluate_forecasts(std::span<const Forecast> forecasts,
                                              const MetricOptions& options) {
  EvaluationResult result;
  result.scenarios.reserve(forecasts.size());
  MetricAccumulator accumulator;
  for (const Forecast& forecast : forecasts) {
    JP_ASSIGN_OR_RETURN(ScenarioMetrics metrics, evaluate_scenario(forecast, options));
    accumulator.add(metrics);
    result.scenarios.push_back(std::move(metrics));
  }
  result.aggregate = accumulator.result();
  return result;
}

}  // namespace jp::eval
