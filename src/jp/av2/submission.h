// AV2 motion-forecasting challenge submission files (av2-spec.md §5): one Parquet file per
// split with columns scenario_id (string), track_id (string), probability (double),
// predicted_trajectory_x / predicted_trajectory_y (LIST<double> of 60), one row per
// (scenario, track, world), worlds in the given order, world k's row of every track carrying
// probability p_k (the multi-world layout since the 2023 change; a single-agent file is the same
// with only the focal track).
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "jp/av2/types.h"
#include "jp/core/status.h"

namespace jp::av2 {

enum class SubmissionKind {
  kMultiWorld,   // every given (scored) track, K worlds
  kSingleAgent,  // only the first (focal) track, its K trajectories
};

// What one scenario contributes.
struct ScenarioSubmission {
  std::string scenario_id;
  std::vector<std::string> track_ids;  // [A] scored tracks, focal first
  std::vector<double> probabilities;   // [K] world probabilities, sum to 1
  std::vector<double> trajectories_W;  // [K, A, 60, 2] f64, city frame, m (world-major)
};

struct SubmissionStats {
  int64_t num_scenarios = 0;
  int64_t num_rows = 0;
  // Scenarios with two equal world probabilities: av2's loader sorts rows by probability with an
  // unstable sort, so such worlds may be misaligned across tracks (av2-spec.md §5).
  int64_t num_scenarios_with_tied_probabilities = 0;
};

// Validates as av2's ChallengeSubmission does (trailing shape (60, 2), as many trajectories per
// track as probabilities, probabilities summing to 1 by numpy.isclose) plus what the metrics need
// (probabilities in [0, 1], finite coordinates, unique non-empty ids, K >= 1); errors name the
// scenario and the cause. Ties are counted and logged as a warning, not rejected.
Expected<std::vector<uint8_t>> submission_to_bytes(std::span<const ScenarioSubmission> scenarios,
                                                   SubmissionKind kind,
                                                   SubmissionStats* stats = nullptr);
// Same, written atomically to `path`.
Expected<SubmissionStats> write_submission(const std::filesystem::path& path,
                                           std::span<const ScenarioSubmission> scenarios,
                                           SubmissionKind kind);

}  // namespace jp::av2
