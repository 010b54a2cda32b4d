// AV2 submission Parquet (av2-spec.md §5): read back cell by cell with our reader and with the
// independent npm reader hyparquet (skips cleanly without node or hyparquet).
#include "jp/av2/submission.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "jp/av2/types.h"
#include "jp/io/parquet_reader.h"
#include "support/shared_dir.h"

#ifndef JP_HYPARQUET_SCRIPT
#error "JP_HYPARQUET_SCRIPT must name tests/io/read_with_hyparquet.mjs"
#endif

namespace jp::av2 {
namespace {

constexpr int kT = kNumFutureSteps;

std::vector<ScenarioSubmission> make_scenarios() {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> coordinate(-3000.0, 3000.0);
  const auto make = [&](std::string id, std::vector<std::string> tracks,
                        std::vector<double> probs) {
    ScenarioSubmission s{std::move(id), std::move(tracks), std::move(probs), {}};
    s.trajectories_W.resize(s.probabilities.size() * s.track_ids.size() * kT * 2);
    for (double& v : s.trajectories_W) v = coordinate(rng);
    return s;
  };
  return {make("0a1e6f0a-1817-4a98-b02e-db8c9327d151", {"138951", "139344", "AV"},
               {0.3, 0.25, 0.2, 0.12, 0.08, 0.05}),
          make("194e339a-c8d2-4a0c-bfad-650994edbb2a", {"41"}, {0.5, 0.2, 0.1, 0.09, 0.07, 0.04}),
          make("ffff", {"1", "2"}, {0.5, 0.5})};  // tied worlds: allowed, counted
}

// Row order: scenario, then track, then world.
struct ExpectedRow {
  std::string scenario_id, track_id;
  double probability;
  std::vector<double> x, y;
};

std::vector<ExpectedRow> expected_rows(const std::vector<ScenarioSubmission>& scenarios,
                                       SubmissionKind kind) {
  std::vector<ExpectedRow> rows;
  for (const ScenarioSubmission& s : scenarios) {
    const size_t tracks = kind == SubmissionKind::kSingleAgent ? 1 : s.track_ids.size();
    for (size_t a = 0; a < tracks; ++a) {
      for (size_t k = 0; k < s.probabilities.size(); ++k) {
        ExpectedRow row{s.scenario_id, s.track_ids[a], s.probabilities[k], {}, {}};
        const double* xy = s.trajectories_W.data() + (k * s.track_ids.size() + a) * kT * 2;
        for (int t = 0; t < kT; ++t) {
          row.x.push_back(xy[2 * t]);
          row.y.push_back(xy[2 * t + 1]);
        }
        rows.push_back(std::move(row));
      }
    }
  }
  return rows;
}

std::vector<double> list_at(const io::Column& column, int64_t row) {
  const auto offsets = column.list_offsets();
  return {column.doubles().begin() + offsets[row], column.doubles().begin() + offsets[row + 1]};
}

class Submission : public ::testing::TestWithParam<SubmissionKind> {};

TEST_P(Submission, OurReaderReadsEveryCellBack) {
  const SubmissionKind kind = GetParam();
  const std::vector<ScenarioSubmission> scenarios = make_scenarios();
  const auto path = jp::testing::make_temp_dir("jp-submission") / "submission.parquet";
  const Expected<SubmissionStats> stats = write_submission(path, scenarios, kind);
  ASSERT_TRUE(stats.has_value()) << stats.error();
  const std::vector<ExpectedRow> rows = expected_rows(scenarios, kind);
  EXPECT_EQ(stats->num_scenarios, 3);
  EXPECT_EQ(stats->num_rows, static_cast<int64_t>(rows.size()));
  EXPECT_EQ(stats->num_rows, kind == SubmissionKind::kMultiWorld ? 3 * 6 + 6 + 2 * 2 : 6 + 6 + 2);
  EXPECT_EQ(stats->num_scenarios_with_tied_probabilities, 1);

  const Expected<io::ParquetFile> file = io::ParquetFile::open(path);
  ASSERT_TRUE(file.has_value()) << file.error();
  ASSERT_EQ(file->num_rows(), static_cast<int64_t>(rows.size()));
  ASSERT_EQ(file->columns().size(), 5u);
  const std::vector<std::string> names = {"scenario_id", "track_id", "probability",
                                          "predicted_trajectory_x", "predicted_trajectory_y"};
  for (size_t i = 0; i < names.size(); ++i) EXPECT_EQ(file->columns()[i].name, names[i]);
  EXPECT_TRUE(file->columns()[0].is_utf8);
  EXPECT_TRUE(file->columns()[1].is_utf8);
  EXPECT_EQ(file->columns()[2].type, io::PhysicalType::kDouble);
  for (int i : {3, 4}) {
    EXPECT_TRUE(file->columns()[i].is_list);
    EXPECT_EQ(file->columns()[i].type, io::PhysicalType::kDouble);
    EXPECT_EQ(file->columns()[i].max_repetition_level, 1);
  }
  const Expected<io::Column> scenario_id = file->read_column("scenario_id");
  const Expected<io::Column> track_id = file->read_column("track_id");
  const Expected<io::Column> probability = file->read_column("probability");
  const Expected<io::Column> x = file->read_column("predicted_trajectory_x");
  const Expected<io::Column> y = file->read_column("predicted_trajectory_y");
  for (const auto* c : {&scenario_id, &track_id, &probability, &x, &y}) {
    ASSERT_TRUE(c->has_value()) << c->error();
    EXPECT_EQ((*c)->null_count(), 0);
  }
  for (size_t r = 0; r < rows.size(); ++r) {
    SCOPED_TRACE(r);
    const auto row = static_cast<int64_t>(r);
    EXPECT_EQ(scenario_id->bytes(row), rows[r].scenario_id);
    EXPECT_EQ(track_id->bytes(row), rows[r].track_id);
    EXPECT_EQ(probability->doubles()[r], rows[r].probability);
    EXPECT_EQ(list_at(*x, row), rows[r].x);
    EXPECT_EQ(list_at(*y, row), rows[r].y);
  }
}

std::string shell_quote(const std::string& text) {
  std::string quoted = "'";
  for (const char c : text) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

std::optional<std::string> run(const std::string& command) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), &pclose);
  if (!pipe) return std::nullopt;
  std::string output;
  char buffer[65536];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe.get())) > 0) output.append(buffer, n);
  if (pclose(pipe.release()) != 0) return std::nullopt;
  return output;
}

TEST_P(Submission, HyparquetReadsEveryCellBack) {
  const char* dir = std::getenv("JP_HYPARQUET_DIR");
  if (dir == nullptr || *dir == '\0') dir = JP_HYPARQUET_DEFAULT_DIR;
  if (!std::filesystem::exists(std::filesystem::path(dir) / "node_modules" / "hyparquet")) {
    GTEST_SKIP() << "no node_modules/hyparquet under JP_HYPARQUET_DIR=" << dir;
  }
  if (!run("node --version >/dev/null 2>&1")) GTEST_SKIP() << "node not found";

  const SubmissionKind kind = GetParam();
  const std::vector<ScenarioSubmission> scenarios = make_scenarios();
  const auto path = jp::testing::make_temp_dir("jp-submission-hyparquet") / "submission.parquet";
  ASSERT_TRUE(write_submission(path, scenarios, kind).has_value());
  const std::optional<std::string> output =
      run("node " + shell_quote(JP_HYPARQUET_SCRIPT) + " " + shell_quote(dir) + " " +
          shell_quote(path.string()));
  ASSERT_TRUE(output.has_value()) << "hyparquet failed to read " << path;
  const nlohmann::json json = nlohmann::json::parse(*output);
  const std::vector<ExpectedRow> rows = expected_rows(scenarios, kind);
  EXPECT_EQ(json["num_rows"].get<size_t>(), rows.size());
  EXPECT_EQ(json["columns"], nlohmann::json({"scenario_id", "track_id", "probability",
                                             "predicted_trajectory_x", "predicted_trajectory_y"}));
  ASSERT_EQ(json["rows"].size(), rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    SCOPED_TRACE(r);
    const nlohmann::json& row = json["rows"][r];
    EXPECT_EQ(row["scenario_id"].get<std::string>(), rows[r].scenario_id);
    EXPECT_EQ(row["track_id"].get<std::string>(), rows[r].track_id);
    EXPECT_EQ(row["probability"].get<double>(), rows[r].probability);
    EXPECT_EQ(row["predicted_trajectory_x"].get<std::vector<double>>(), rows[r].x);
    EXPECT_EQ(row["predicted_trajectory_y"].get<std::vector<double>>(), rows[r].y);
  }
}

INSTANTIATE_TEST_SUITE_P(Kinds, Submission,
                         ::testing::Values(SubmissionKind::kMultiWorld,
                                           SubmissionKind::kSingleAgent),
                         [](const auto& info) {
                           return info.param == SubmissionKind::kMultiWorld ? "Multi" : "Single";
                         });

TEST(SubmissionErrors, InvalidScenariosAreRejectedWithTheirId) {
  const auto error_of = [](std::vector<ScenarioSubmission> scenarios) {
    const Expected<std::vector<uint8_t>> bytes =
        submission_to_bytes(scenarios, SubmissionKind::kMultiWorld);
    return bytes.has_value() ? std::string("<no error>") : bytes.error();
  };
  std::vector<ScenarioSubmission> s = make_scenarios();
  s[1].probabilities[0] = 0.6;
  EXPECT_EQ(error_of(s),
            "submission scenario '194e339a-c8d2-4a0c-bfad-650994edbb2a': "
            "probabilities sum to 1.100000, not 1");
  s = make_scenarios();
  s[0].trajectories_W.pop_back();
  EXPECT_NE(error_of(s).find("expected K*A*60*2 = 2160"), std::string::npos) << error_of(s);
  s = make_scenarios();
  s[2].probabilities = {1.5, -0.5};
  EXPECT_NE(error_of(s).find("probability 1.500000 outside [0, 1]"), std::string::npos);
  s = make_scenarios();
  s[2].scenario_id = s[0].scenario_id;
  EXPECT_EQ(error_of(s), "submission: duplicate scenario '0a1e6f0a-1817-4a98-b02e-db8c9327d151'");
  s = make_scenarios();
  s[0].track_ids[2] = "138951";
  EXPECT_NE(error_of(s).find("duplicate track id '138951'"), std::string::npos);
  s = make_scenarios();
  s[0].trajectories_W[17] = std::nan("");
  EXPECT_NE(error_of(s).find("non-finite"), std::string::npos);
  EXPECT_EQ(error_of({}), "submission: no scenarios to write");
  const Expected<SubmissionStats> written =
      write_submission("no/such/dir/sub.parquet", make_scenarios(), SubmissionKind::kMultiWorld);
  ASSERT_FALSE(written.has_value());
  EXPECT_NE(written.error().find("no/such/dir/sub.parquet"), std::string::npos) << written.error();
}

}  // namespace
}  // namespace jp::av2
