// Forecast: the joint (multi-world) prediction for one scenario, in the city frame, as the
// evaluation and the submission writers see it (av2-spec.md §4.3, §5). A single-agent
// forecast is the same structure read through its first (focal) actor.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "jp/av2/submission.h"
#include "jp/av2/types.h"
#include "jp/core/status.h"

namespace jp::eval {

inline constexpr int kNumFutureSteps = av2::kNumFutureSteps;  // 60 steps, timesteps 50..109

// Ground-truth futures of the scored actors. AV2's metric code assumes dense futures
// (av2-spec.md §1.3); `valid` lets incomplete ones be evaluated and counted (docs/evaluation.md).
struct GroundTruth {
  std::vector<double> positions_W;  // [A, T, 2] f64, city frame, m (0 where invalid)
  std::vector<uint8_t> valid;       // [A, T] u8, 1 = observed at that future step
};

struct Forecast {
  std::string scenario_id;
  std::vector<std::string> track_ids;  // [A] scored tracks (categories 2, 3), focal first
  int num_worlds = 0;                  // K
  int num_steps = kNumFutureSteps;     // T
  std::vector<double> pred_W;          // [K, A, T, 2] f64, city frame, m; world k = row k
  std::vector<double> probs;           // [K] world probabilities, shared by all actors of a world
  std::optional<GroundTruth> gt;       // absent for test-split predictions

  int num_actors() const { return static_cast<int>(track_ids.size()); }
  // The [T, 2] trajectory of actor `actor_idx` in world `world_idx`.
  std::span<const double> trajectory(int world_idx, int actor_idx) const;
  std::span<double> trajectory(int world_idx, int actor_idx);
  // The [T, 2] ground truth and [T] validity of one actor (gt must be present).
  std::span<const double> gt_trajectory(int actor_idx) const;
  std::span<const uint8_t> gt_valid(int actor_idx) const;
};

// A Forecast of the given shape, zero-filled (probabilities uniform).
Forecast make_forecast(std::string scenario_id, std::vector<std::string> track_ids, int num_worlds,
                       int num_steps = kNumFutureSteps, bool with_gt = false);

// Limits the checks apply.
struct ForecastChecks {
  std::optional<int> num_worlds;      // required K (e.g. 6); any K >= 1 when unset
  int num_steps = kNumFutureSteps;    // required T
  bool require_gt = false;            // ground truth must be present
  double max_abs_coordinate_m = av2::kMaxAbsCoordinate_m;  // |x|, |y| (av2/types.h)
};

// Checks shapes, finiteness, probabilities (each in [0, 1], sum 1 within numpy.isclose's
// tolerance |1 - sum| <= 1e-8 + 1e-5 * |sum|, as av2's submission check, av2-spec.md §5),
// non-empty and unique track ids. The message names the scenario and the cause.
Status validate(const Forecast& forecast, const ForecastChecks& checks = {});

// The submission rows of forecasts (same [K, A, T, 2] layout; T must be 60). For the
// single-agent file pass forecasts whose worlds are the focal's own modes (naive assembly):
// recombined worlds may repeat a focal mode.
std::vector<av2::ScenarioSubmission> to_submission(std::span<const Forecast> forecasts);

// How far a forecast's worlds are apart: the mean over its actors of the mean distance between
// the final positions of every pair of worlds, m (0 for K = 1 or no actors). A generative model
// whose K samples collapse onto one world has a spread near 0.
double world_spread(const Forecast& forecast);

// True when |1 - sum| <= 1e-8 + 1e-5 * |sum| (numpy.isclose(1, sum)).
bool probabilities_sum_to_one(std::span<const double> probs);

}  // namespace jp::eval
