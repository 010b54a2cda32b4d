#include "jp/av2/submission.h"

#include <cmath>
#include <string>
#include <unordered_set>
#include <utility>

#include "jp/av2/types.h"
#include "jp/core/file_util.h"
#include "jp/core/log.h"
#include "jp/io/parquet_writer.h"

namespace jp::av2 {

namespace {

Status validate_scenario(const ScenarioSubmission& s) {
  const std::string where = "submission scenario '" + s.scenario_id + "'";
  if (s.scenario_id.empty()) return Error{"submission: empty scenario id"};
  if (s.track_ids.empty()) return Error{where + ": no tracks"};
  std::unordered_set<std::string_view> seen;
  for (const std::string& id : s.track_ids) {
    if (id.empty()) return Error{where + ": empty track id"};
    if (!seen.insert(id).second) return Error{where + ": duplicate track id '" + id + "'"};
  }
  const size_t num_worlds = s.probabilities.size();
  if (num_worlds == 0) return Error{where + ": no world probabilities"};
  const size_t expected = num_worlds * s.track_ids.size() * kNumFutureSteps * 2;
  if (s.trajectories_W.size() != expected) {
    return Error{where + ": trajectories hold " + std::to_string(s.trajectories_W.size()) +
                 " values, expected K*A*60*2 = " + std::to_string(expected)};
  }
  double sum = 0.0;
  for (const double p : s.probabilities) {
    if (!std::isfinite(p) || p < 0.0 || p > 1.0) {
      return Error{where + ": probability " + std::to_string(p) + " outside [0, 1]"};
    }
    sum += p;
  }
  // numpy.isclose(1, sum), as ChallengeSubmission.__post_init__ checks.
  if (!(std::abs(1.0 - sum) <= 1e-8 + 1e-5 * std::abs(sum))) {
    return Error{where + ": probabilities sum to " + std::to_string(sum) + ", not 1"};
  }
  for (const double v : s.trajectories_W) {
    if (!std::isfinite(v)) return Error{where + ": non-finite trajectory coordinate"};
  }
  return Status::ok();
}

bool has_tied_probabilities(const std::vector<double>& probabilities) {
  for (size_t i = 0; i < probabilities.size(); ++i) {
    for (size_t j = i + 1; j < probabilities.size(); ++j) {
      if (probabilities[i] == probabilities[j]) return true;
    }
  }
  return false;
}

}  // namespace

Expected<std::vector<uint8_t>> submission_to_bytes(std::span<const ScenarioSubmission> scenarios,
                                                   SubmissionKind kind, SubmissionStats* stats) {
  SubmissionStats counts;
  std::unordered_set<std::string_view> seen;
  for (const ScenarioSubmission& s : scenarios) {
    JP_RETURN_IF_ERROR(validate_scenario(s));
    if (!seen.insert(s.scenario_id).second) {
      return Error{"submission: duplicate scenario '" + s.scenario_id + "'"};
    }
    const size_t tracks = kind == SubmissionKind::kSingleAgent ? 1 : s.track_ids.size();
    counts.num_rows += static_cast<int64_t>(tracks * s.probabilities.size());
    counts.num_scenarios_with_tied_probabilities += has_tied_probabilities(s.probabilities);
  }
  counts.num_scenarios = static_cast<int64_t>(scenarios.size());
  if (counts.num_rows == 0) return Error{"submission: no scenarios to write"};

  std::vector<std::string> scenario_id, track_id;
  std::vector<double> probability;
  std::vector<std::vector<double>> xs, ys;
  scenario_id.reserve(counts.num_rows);
  track_id.reserve(counts.num_rows);
  probability.reserve(counts.num_rows);
  xs.reserve(counts.num_rows);
  ys.reserve(counts.num_rows);
  for (const ScenarioSubmission& s : scenarios) {
    const size_t num_actors = s.track_ids.size();
    const size_t tracks = kind == SubmissionKind::kSingleAgent ? 1 : num_actors;
    // Rows by track, then world (ChallengeSubmission.to_parquet's order): row k of every track
    // belongs to world k.
    for (size_t actor_idx = 0; actor_idx < tracks; ++actor_idx) {
      for (size_t world_idx = 0; world_idx < s.probabilities.size(); ++world_idx) {
        const double* xy =
            s.trajectories_W.data() + (world_idx * num_actors + actor_idx) * kNumFutureSteps * 2;
        std::vector<double> x(kNumFutureSteps), y(kNumFutureSteps);
        for (int step_idx = 0; step_idx < kNumFutureSteps; ++step_idx) {
          x[step_idx] = xy[2 * step_idx];
          y[step_idx] = xy[2 * step_idx + 1];
        }
        scenario_id.push_back(s.scenario_id);
        track_id.push_back(s.track_ids[actor_idx]);
        probability.push_back(s.probabilities[world_idx]);
        xs.push_back(std::move(x));
        ys.push_back(std::move(y));
      }
    }
  }
  if (counts.num_scenarios_with_tied_probabilities > 0) {
    log::warn(
        "submission: {} of {} scenarios have tied world probabilities; av2's loader may "
        "misalign their worlds across tracks",
        counts.num_scenarios_with_tied_probabilities, counts.num_scenarios);
  }

  // Like pandas.DataFrame.to_parquet (pyarrow): SNAPPY pages, dictionary encoding.
  io::WriterOptions options;
  options.codec = io::Codec::kSnappy;
  options.dictionary = true;
  options.created_by = "jointpred AV2 submission writer";
  io::ParquetWriter writer(options);
  writer.add_string_column("scenario_id", std::move(scenario_id));
  writer.add_string_column("track_id", std::move(track_id));
  writer.add_double_column("probability", std::move(probability));
  writer.add_double_list_column("predicted_trajectory_x", std::move(xs));
  writer.add_double_list_column("predicted_trajectory_y", std::move(ys));
  JP_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, writer.to_bytes());
  if (stats != nullptr) *stats = counts;
  return bytes;
}

Expected<SubmissionStats> write_submission(const std::filesystem::path& path,
                                           std::span<const ScenarioSubmission> scenarios,
                                           SubmissionKind kind) {
  SubmissionStats stats;
  Expected<std::vector<uint8_t>> bytes = submission_to_bytes(scenarios, kind, &stats);
  if (!bytes) return Error{path.string() + ": " + bytes.error()};
  JP_RETURN_IF_ERROR(write_file_atomic(path, *bytes));
  return stats;
}

}  // namespace jp::av2
