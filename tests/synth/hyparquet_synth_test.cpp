// A generated scenario parquet must be readable by an independent standard reader: the npm
// package hyparquet under node (tests/io/read_with_hyparquet.mjs prints the file as JSON).
// scripts/setup installs hyparquet into <build>/npm; JP_HYPARQUET_DIR names another folder whose
// node_modules holds it. Without it (or without node) the test skips.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "jp/synth/dataset_writer.h"
#include "support/shared_dir.h"

#ifndef JP_IO_TEST_DIR
#error "JP_IO_TEST_DIR must point at tests/io"
#endif

namespace jp::synth {
namespace {

std::string shell_quote(const std::string& text) {
  std::string quoted = "'";
  for (const char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

// Runs a command and returns its stdout; nullopt when it fails.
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

std::optional<std::string> hyparquet_dir() {
  const char* dir = std::getenv("JP_HYPARQUET_DIR");
  if (dir == nullptr || *dir == '\0') dir = JP_HYPARQUET_DEFAULT_DIR;
  if (!std::filesystem::exists(std::filesystem::path(dir) / "node_modules" / "hyparquet"))
    return std::nullopt;
  return std::string(dir);
}

void expect_readable(const std::string& dir, const GeneratedScenario& generated, bool test_split) {
  const auto root = jp::testing::make_temp_dir("jp-synth-hyparquet");
  ASSERT_TRUE(write_scenario_folder(generated, root, test_split));
  const std::string& id = generated.scenario.scenario_id;
  const auto path = root / id / ("scenario_" + id + ".parquet");
  av2::Scenario expected = generated.scenario;
  if (test_split) strip_future(expected);

  const std::string script = std::string(JP_IO_TEST_DIR) + "/read_with_hyparquet.mjs";
  const auto output = run("node " + shell_quote(script) + " " + shell_quote(dir) + " " +
                          shell_quote(path.string()));
  ASSERT_TRUE(output.has_value()) << "hyparquet failed to read " << path;
  const nlohmann::json json = nlohmann::json::parse(*output);
  EXPECT_EQ(json["num_rows"].get<int64_t>(), expected.num_rows);
  const std::vector<std::string> columns = {
      "observed",      "track_id",       "object_type",    "object_category",
      "timestep",      "position_x",     "position_y",     "heading",
      "velocity_x",    "velocity_y",     "scenario_id",    "start_timestamp",
      "end_timestamp", "num_timestamps", "focal_track_id", "city"};
  EXPECT_EQ(json["columns"].get<std::vector<std::string>>(), columns);
  const nlohmann::json& rows = json["rows"];
  ASSERT_EQ(static_cast<int64_t>(rows.size()), expected.num_rows);
  // Rows in track then timestep order; check every row's key cells and the values of some.
  size_t row = 0;
  for (const av2::Track& track : expected.tracks) {
    for (size_t s = 0; s < track.states.size(); ++s, ++row) {
      const nlohmann::json& r = rows[row];
      const av2::ObjectState& state = track.states[s];
      ASSERT_EQ(r["track_id"].get<std::string>(), track.track_id) << row;
      ASSERT_EQ(r["timestep"].get<std::string>(), std::to_string(state.timestep)) << row;
      ASSERT_EQ(r["observed"].get<bool>(), state.observed) << row;
      if (s == 0 || s + 1 == track.states.size() || row % 97 == 0) {
        EXPECT_EQ(r["object_type"].get<std::string>(), av2::to_string(track.object_type));
        EXPECT_EQ(r["object_category"].get<std::string>(),
                  std::to_string(static_cast<int>(track.category)));
        EXPECT_EQ(r["position_x"].get<double>(), state.x_W);
        EXPECT_EQ(r["position_y"].get<double>(), state.y_W);
        EXPECT_EQ(r["heading"].get<double>(), state.heading_W);
        EXPECT_EQ(r["velocity_x"].get<double>(), state.vx_W);
        EXPECT_EQ(r["velocity_y"].get<double>(), state.vy_W);
        EXPECT_EQ(r["scenario_id"].get<std::string>(), id);
        EXPECT_EQ(r["focal_track_id"].get<std::string>(), expected.focal_track_id);
        EXPECT_EQ(r["city"].get<std::string>(), expected.city);
        EXPECT_EQ(r["num_timestamps"].get<std::string>(), "110");
        EXPECT_EQ(r["start_timestamp"].get<double>(), expected.start_timestamp_ns);
      }
    }
  }
}

TEST(SynthHyparquet, ReadsGeneratedScenarios) {
  const auto dir = hyparquet_dir();
  if (!dir)
    GTEST_SKIP() << "no node_modules/hyparquet under JP_HYPARQUET_DIR (or the build's npm folder)";
  if (!run("node --version >/dev/null 2>&1")) GTEST_SKIP() << "node not found";
  GeneratorConfig config;
  config.seed = 77;
  const ScenarioGenerator generator(config);
  expect_readable(*dir, generator.generate(0), false);
  expect_readable(*dir, generator.generate(1), true);
}

}  // namespace
}  // namespace jp::synth
