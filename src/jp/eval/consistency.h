// Scene consistency of predicted worlds on interaction scenes (docs/evaluation.md, "Scene
// consistency"). An interaction scene labels two actors whose paths meet at a conflict point and
// which of them passed it first (the synthetic interaction benchmark, docs/synth.md). A world is
// read the same way as the truth: the order in which its two trajectories reach the conflict
// point. A world in which both reach it within `min_separation_steps` of each other claims the
// point for both at once ("both go first"): it is contradictory, whatever actorCR says.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/core/status.h"
#include "jp/eval/forecast.h"
#include "jp/eval/metrics.h"

namespace jp::eval {

// The labelled outcome of one interaction scene.
struct InteractionOutcome {
  std::string kind;                   // e.g. junction_order, merge_order, pedestrian_yield
  std::array<std::string, 2> actors;  // track ids of the two actors
  double conflict_x = 0.0;            // conflict point, city frame, m
  double conflict_y = 0.0;
  int outcome = 0;                    // 0: actors[0] passed first, 1: actors[1] passed first
};

struct ConsistencyOptions {
  double reach_radius_m = 3.0;   // a trajectory reaches the conflict point within this distance
  int min_separation_steps = 10; // passing within 1 s of each other is "both at once"
};

// How one world (or the truth) orders the two actors.
enum class PassOrder : uint8_t {
  kFirstActorFirst = 0,   // actors[0] reaches the point first (or alone)
  kSecondActorFirst = 1,  // actors[1] first (or alone)
  kContradictory = 2,     // both reach it within min_separation_steps: both go first
  kNeither = 3,           // neither reaches it: the world does not decide the interaction
};
const char* to_string(PassOrder order);

// The order of two [T, 2] trajectories at the conflict point.
PassOrder pass_order(std::span<const double> first_W, std::span<const double> second_W,
                     double conflict_x, double conflict_y, const ConsistencyOptions& options = {});

struct ScenarioConsistency {
  std::vector<PassOrder> world_order;  // [K]
  int best_world = 0;                  // the metrics' best world (min SFDE)
  int num_contradictory = 0;           // worlds with kContradictory
  bool best_world_true = false;        // the best world follows the labelled outcome
  bool true_outcome_covered = false;   // some world follows the labelled outcome
  bool both_outcomes_covered = false;  // the worlds contain both orders
};

// Errors: an actor of the label is not among the forecast's tracks (the message names it), or
// best_world is out of range.
Expected<ScenarioConsistency> evaluate_consistency(const Forecast& forecast,
                                                   const InteractionOutcome& label, int best_world,
                                                   const ConsistencyOptions& options = {});

struct AggregateConsistency {
  int num_scenarios = 0;               // labelled scenarios evaluated
  int num_worlds = 0;                  // worlds over those scenarios
  double contradictory_world_share = 0.0;  // contradictory worlds / worlds, pooled
  double best_world_true_rate = 0.0;       // share of scenarios whose best world is right
  double true_outcome_coverage = 0.0;      // share with some world following the truth
  double both_outcomes_share = 0.0;        // share whose worlds hold both orders
};

class ConsistencyAccumulator {
 public:
  void add(const ScenarioConsistency& scenario);
  AggregateConsistency result() const;

 private:
  int scenarios_ = 0;
  int worlds_ = 0;
  int contradictory_ = 0;
  int best_true_ = 0;
  int covered_ = 0;
  int both_ = 0;
};

// The labelled scenarios of a data set: scenario id -> outcome, from the
// interaction_<id>.json files beside the scenarios that have one (synth/interaction_label.h).
// A label that does not read or validate is an error naming the file.
Expected<std::map<std::string, InteractionOutcome>> read_interaction_outcomes(
    const av2::DatasetIndex& index);

// The consistency of every forecast that has a label, with its metrics' best world (forecasts
// and metrics in the same order, as evaluate_forecasts returns them).
Expected<AggregateConsistency> evaluate_consistency(
    std::span<const Forecast> forecasts, std::span<const ScenarioMetrics> metrics,
    const std::map<std::string, InteractionOutcome>& labels, const ConsistencyOptions& options = {});

// The forecast to show as an example: a labelled interaction scene before any other, and among
// those the one whose worlds are furthest apart (world_spread); the first on ties; nullptr when
// `forecasts` is empty. The demo's and the experiment's figure scene.
const Forecast* most_spread_forecast(std::span<const Forecast> forecasts,
                                     const std::map<std::string, InteractionOutcome>& labels);

}  // namespace jp::eval
