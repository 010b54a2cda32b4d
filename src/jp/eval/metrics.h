// AV2 motion-forecasting metrics (av2-spec.md §4; definitions and choices in docs/evaluation.md).
//
// Single-agent (focal actor, K modes): minADE, minFDE, MR, brier-minFDE, with the best mode by FDE.
// Multi-world (all scored actors, K worlds): minSADE, minSFDE, actorMR, actorCR, brier-minSFDE,
// with the best world by mean-over-actors FDE. Alternative readings (independent min of ADE, Brier
// of the best Brier world, collision rate of the least-colliding world) are reported alongside.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "jp/core/status.h"
#include "jp/eval/forecast.h"

namespace jp::eval {

struct MetricOptions {
  double miss_threshold_m = 2.0;       // miss iff FDE > threshold (strict), av2 default
  double collision_threshold_m = 1.0;  // collision iff centre distance < threshold (strict)
  // AV2 assumes complete futures of scored actors. When false, incomplete ones are evaluated on
  // their valid steps (docs/evaluation.md); when true, any invalid step is an error.
  bool require_complete_gt = false;
};

// Per-trajectory errors of one actor against its ground truth, over K trajectories laid out as
// [K, T, 2]. Steps with valid == 0 are skipped; FDE is taken at the last valid step. The actor
// must have at least one valid step.
void displacement_errors(std::span<const double> trajectories_W, int num_trajectories,
                         std::span<const double> gt_W, std::span<const uint8_t> valid,
                         std::span<double> ade, std::span<double> fde);

struct SingleAgentMetrics {
  int best_mode = 0;                 // argmin_k FDE_k (first index on ties)
  double min_fde = 0.0;              // FDE of the best mode, m
  double min_ade = 0.0;              // ADE of the min-FDE mode, m
  double miss = 0.0;                 // 1 if min_fde > miss threshold, else 0
  double brier_min_fde = 0.0;        // min_fde + (1 - p_best)^2
  double brier_min_ade = 0.0;        // min_ade + (1 - p_best)^2
  double min_ade_independent = 0.0;  // alternative reading: min_k ADE_k
  std::vector<double> ade;           // [K] m
  std::vector<double> fde;           // [K] m
};

struct MultiWorldMetrics {
  int best_world = 0;                       // argmin_k WFDE_k (first index on ties)
  int best_world_by_ade = 0;                // argmin_k WADE_k
  double min_sfde = 0.0;                    // WFDE of the best world, m
  double min_sade = 0.0;                    // WADE of the best world, m
  double actor_mr = 0.0;                    // missed / evaluated actors in the best world
  double actor_cr = 0.0;                    // colliding / evaluated actors in the best world
  double brier_min_sfde = 0.0;              // min_sfde + (1 - p_best)^2
  int num_actors = 0;                       // evaluated actors (with at least one valid gt step)
  int num_missed_actors = 0;                // in the best world
  int num_collided_actors = 0;              // in the best world
  double min_sade_independent = 0.0;        // alternative: min_k WADE_k
  double brier_min_sfde_independent = 0.0;  // alternative: min_k (WFDE_k + (1 - p_k)^2)
  double actor_cr_min_over_worlds = 0.0;    // alternative: min_k colliding fraction in world k
  std::vector<double> world_ade;            // [K] m
  std::vector<double> world_fde;            // [K] m
  std::vector<double> world_brier_fde;      // [K]
  std::vector<uint8_t> world_misses;        // [A, K] 1 = FDE above threshold (0 if not evaluated)
  std::vector<uint8_t> world_collisions;    // [A, K] 1 = collides with another predicted actor
};

struct ScenarioMetrics {
  std::string scenario_id;
  int num_worlds = 0;                        // K
  int num_actors = 0;                        // A (scored, submitted)
  int num_steps = 0;                         // T
  int num_incomplete_actors = 0;             // actors with at least one invalid gt step
  int num_actors_without_gt = 0;             // actors with no valid gt step (not evaluated)
  std::optional<MultiWorldMetrics> multi;    // absent when no actor has a valid step
  std::optional<SingleAgentMetrics> single;  // absent when the focal has no valid step
};

// The AV2 collision matrix [A, K]: actor a collides in world k iff some other actor b of the same
// world is closer than the threshold at the same step (predictions only, all steps).
std::vector<uint8_t> world_collisions(const Forecast& forecast, double threshold_m);

// Metrics of one scenario. The forecast must carry ground truth; it is validated first.
Expected<ScenarioMetrics> evaluate_scenario(const Forecast& forecast,
                                            const MetricOptions& options = {});

struct AggregateMetrics {
  int num_scenarios = 0;         // scenarios evaluated
  int num_multi_scenarios = 0;   // with multi-world metrics
  int num_single_scenarios = 0;  // with single-agent metrics
  int num_actors = 0;            // evaluated scored actors, pooled
  int num_missed_actors = 0;
  int num_collided_actors = 0;
  int num_incomplete_actors = 0;
  int num_actors_without_gt = 0;
  // Multi-world: means over scenarios, except actorMR/actorCR pooled over actors.
  double min_sade = 0.0;
  double min_sfde = 0.0;
  double actor_mr = 0.0;
  double actor_cr = 0.0;
  double brier_min_sfde = 0.0;
  double actor_mr_scenario_mean = 0.0;
  double actor_cr_scenario_mean = 0.0;
  double min_sade_independent = 0.0;
  double brier_min_sfde_independent = 0.0;
  double actor_cr_min_over_worlds = 0.0;
  // Single-agent (focal): means over scenarios.
  double min_ade = 0.0;
  double min_fde = 0.0;
  double miss_rate = 0.0;
  double brier_min_fde = 0.0;
  double brier_min_ade = 0.0;
  double min_ade_independent = 0.0;
};

// Accumulates scenario metrics into data-set values (streaming; order-independent up to rounding).
class MetricAccumulator {
 public:
  void add(const ScenarioMetrics& metrics);
  AggregateMetrics result() const;

 private:
  AggregateMetrics sums_;
};

struct EvaluationResult {
  std::vector<ScenarioMetrics> scenarios;  // in input order
  AggregateMetrics aggregate;
};

// Evaluates every forecast; the first invalid one is an error naming its scenario.
Expected<EvaluationResult> evaluate_forecasts(std::span<const Forecast> forecasts,
                                              const MetricOptions& options = {});

}  // namespace jp::eval
