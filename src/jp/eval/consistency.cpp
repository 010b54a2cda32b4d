#include "jp/eval/consistency.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <system_error>

#include "jp/synth/interaction_label.h"

namespace jp::eval {

namespace {

constexpr int kNever = -1;

// First step at which the [T, 2] trajectory is within the radius of the point, or kNever.
int first_reach(std::span<const double> trajectory_W, double x, double y, double radius) {
  const int steps = static_cast<int>(trajectory_W.size() / 2);
  const double r2 = radius * radius;
  for (int t = 0; t < steps; ++t) {
    const double dx = trajectory_W[2 * static_cast<size_t>(t)] - x;
    const double dy = trajectory_W[2 * static_cast<size_t>(t) + 1] - y;
    if (dx * dx + dy * dy <= r2) return t;
  }
  return kNever;
}

int track_index(const Forecast& forecast, const std::string& track_id) {
  const auto it = std::find(forecast.track_ids.begin(), forecast.track_ids.end(), track_id);
  return it == forecast.track_ids.end() ? -1 : static_cast<int>(it - forecast.track_ids.begin());
}

}  // namespace

const char* to_string(PassOrder order) {
  switch (order) {
    case PassOrder::kFirstActorFirst: return "first";
    case PassOrder::kSecondActorFirst: return "second";
    case PassOrder::kContradictory: return "both";
    case PassOrder::kNeither: return "neither";
  }
  return "?";
}

PassOrder pass_order(std::span<const double> first_W, std::span<const double> second_W,
                     double conflict_x, double conflict_y, const ConsistencyOptions& options) {
  const int a = first_reach(first_W, conflict_x, conflict_y, options.reach_radius_m);
  const int b = first_reach(second_W, conflict_x, conflict_y, options.reach_radius_m);
  if (a == kNever && b == kNever) return PassOrder::kNeither;
  if (b == kNever) return PassOrder::kFirstActorFirst;
  if (a == kNever) return PassOrder::kSecondActorFirst;
  if (std::abs(a - b) < options.min_separation_steps) return PassOrder::kContradictory;
  return a < b ? PassOrder::kFirstActorFirst : PassOrder::kSecondActorFirst;
}

Expected<ScenarioConsistency> evaluate_consistency(const Forecast& forecast,
                                                   const InteractionOutcome& label, int best_world,
                                                   const ConsistencyOptions& options) {
  std::array<int, 2> index{};
  for (int i = 0; i < 2; ++i) {
    index[static_cast<size_t>(i)] = track_index(forecast, label.actors[static_cast<size_t>(i)]);
    if (index[static_cast<size_t>(i)] < 0) {
      return Error{forecast.scenario_id + ": interaction actor " +
                   label.actors[static_cast<size_t>(i)] + " is not a predicted track"};
    }
  }
  if (label.outcome != 0 && label.outcome != 1) {
    return Error{forecast.scenario_id + ": interaction outcome must be 0 or 1"};
  }
  if (best_world < 0 || best_world >= forecast.num_worlds) {
    return Error{forecast.scenario_id + ": best world out of range"};
  }
  ScenarioConsistency out;
  out.best_world = best_world;
  const auto truth = static_cast<PassOrder>(label.outcome);
  bool seen_first = false, seen_second = false;
  for (int k = 0; k < forecast.num_worlds; ++k) {
    const PassOrder order = pass_order(forecast.trajectory(k, index[0]), forecast.trajectory(k, index[1]),
                                       label.conflict_x, label.conflict_y, options);
    out.world_order.push_back(order);
    out.num_contradictory += order == PassOrder::kContradictory;
    out.true_outcome_covered |= order == truth;
    seen_first |= order == PassOrder::kFirstActorFirst;
    seen_second |= order == PassOrder::kSecondActorFirst;
  }
  out.both_outcomes_covered = seen_first && seen_second;
  out.best_world_true = out.world_order[static_cast<size_t>(best_world)] == truth;
  return out;
}

void ConsistencyAccumulator::add(const ScenarioConsistency& scenario) {
  ++scenarios_;
  worlds_ += static_cast<int>(scenario.world_order.size());
  contradictory_ += scenario.num_contradictory;
  best_true_ += scenario.best_world_true;
  covered_ += scenario.true_outcome_covered;
  both_ += scenario.both_outcomes_covered;
}

AggregateConsistency ConsistencyAccumulator::result() const {
  AggregateConsistency out;
  out.num_scenarios = scenarios_;
  out.num_worlds = worlds_;
  if (scenarios_ == 0) return out;
  const double n = scenarios_;
  out.contradictory_world_share = worlds_ > 0 ? static_cast<double>(contradictory_) / worlds_ : 0.0;
  out.best_world_true_rate = best_true_ / n;
  out.true_outcome_coverage = covered_ / n;
  out.both_outcomes_share = both_ / n;
  return out;
}

Expected<std::map<std::string, InteractionOutcome>> read_interaction_outcomes(
    const av2::DatasetIndex& index) {
  std::map<std::string, InteractionOutcome> out;
  for (const av2::ScenarioFiles& files : index.scenarios) {
    const auto path = files.dir / synth::interaction_label_file_name(files.scenario_id);
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) continue;
    JP_ASSIGN_OR_RETURN(const synth::InteractionLabel label, synth::read_interaction_label(path));
    InteractionOutcome outcome;
    outcome.kind = std::string(synth::to_string(label.kind));
    outcome.actors = label.actors;
    outcome.conflict_x = label.conflict_point[0];
    outcome.conflict_y = label.conflict_point[1];
    outcome.outcome = label.outcome;
    out.emplace(files.scenario_id, std::move(outcome));
  }
  return out;
}

Expected<AggregateConsistency> evaluate_consistency(
    std::span<const Forecast> forecasts, std::span<const ScenarioMetrics> metrics,
    const std::map<std::string, InteractionOutcome>& labels, const ConsistencyOptions& options) {
  if (forecasts.size() != metrics.size()) {
    return Error{"evaluate_consistency: forecasts and metrics differ in number"};
  }
  ConsistencyAccumulator acc;
  for (size_t i = 0; i < forecasts.size(); ++i) {
    const auto label = labels.find(forecasts[i].scenario_id);
    if (label == labels.end() || !metrics[i].multi) continue;
    JP_ASSIGN_OR_RETURN(const auto scenario,
                        evaluate_consistency(forecasts[i], label->second,
                                             metrics[i].multi->best_world, options));
    acc.add(scenario);
  }
  return acc.result();
}

const Forecast* most_spread_forecast(std::span<const Forecast> forecasts,
                                     const std::map<std::string, InteractionOutcome>& labels) {
  const Forecast* chosen = nullptr;
  bool chosen_labelled = false;
  double chosen_spread = 0.0;
  for (const auto& f : forecasts) {
    const bool labelled = labels.count(f.scenario_id) > 0;
    const double spread = world_spread(f);
    if (chosen == nullptr || (labelled && !chosen_labelled) ||
        (labelled == chosen_labelled && spread > chosen_spread)) {
      chosen = &f;
      chosen_labelled = labelled;
      chosen_spread = spread;
    }
  }
  return chosen;
}

}  // namespace jp::eval
