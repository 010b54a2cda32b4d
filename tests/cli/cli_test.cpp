// The jointpred binary as a user runs it: exit codes, one-line errors, JSON keys.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "support/run_binary.h"
#include "support/shared_dir.h"

namespace {

using jp::testing::RunResult;

RunResult run(const std::string& args) {
  return jp::testing::run_binary(JP_BINARY, args);
}

TEST(Cli, HelpAndUnknownCommand) {
  EXPECT_EQ(run("--help").exit_code, 0);
  EXPECT_EQ(run("inspect --help").exit_code, 0);
  EXPECT_NE(run("no-such-command").exit_code, 0);
  EXPECT_NE(run("").exit_code, 0);
}

TEST(Cli, InspectMissingPathIsOneLineError) {
  const auto result = run("inspect does/not/exist");
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_EQ(result.err, "jointpred: does/not/exist: no such file or folder\n");
}

TEST(Cli, InspectBrokenScenarioFails) {
  const auto dir = jp::testing::make_temp_dir("jp-cli-bad");
  const std::string id = "11111111-2222-4333-8444-555555555555";
  std::filesystem::create_directories(dir / id);
  const auto parquet = dir / id / ("scenario_" + id + ".parquet");
  std::FILE* f = std::fopen(parquet.c_str(), "wb");
  std::fputs("PAR1garbagePAR1", f);
  std::fclose(f);
  f = std::fopen((dir / id / ("log_map_archive_" + id + ".json")).c_str(), "wb");
  std::fputs("{}", f);
  std::fclose(f);
  const auto result = run("inspect " + (dir / id).string());
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_EQ(result.err.find("jointpred: " + parquet.string() + ": "), 0u) << result.err;
  EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 1) << result.err;
}

TEST(Cli, InspectJsonOnSharedData) {
  JP_REQUIRE_SHARED();
  const auto root = *jp::testing::shared_dir() / "data" / "av2";
  const auto result = run("inspect --json " + root.string());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto json = nlohmann::json::parse(result.out);
  ASSERT_EQ(json["scenarios"].size(), 8u);
  EXPECT_TRUE(json["skipped"].empty());
  bool found = false;
  for (const auto& s : json["scenarios"]) {
    for (const char* key : {"scenario_id", "city", "focal_track_id", "num_tracks", "num_rows",
                            "rows_by_object_type", "tracks_by_category", "scored_track_ids",
                            "num_lane_segments", "num_pedestrian_crossings",
                            "num_drivable_areas", "has_future"}) {
      EXPECT_TRUE(s.contains(key)) << key;
    }
    if (s["scenario_id"] == "0a1e6f0a-1817-4a98-b02e-db8c9327d151") {
      found = true;
      EXPECT_EQ(s["city"], "austin");
      EXPECT_EQ(s["focal_track_id"], "138951");
      EXPECT_EQ(s["num_tracks"], 58);
      EXPECT_EQ(s["num_rows"], 2434);
      EXPECT_EQ(s["rows_by_object_type"]["vehicle"], 1774);
      EXPECT_EQ(s["tracks_by_category"]["0"], 51);
      EXPECT_EQ(s["tracks_by_category"]["3"], 1);
      EXPECT_EQ(s["scored_track_ids"], nlohmann::json::array({"138951", "139344"}));
      EXPECT_EQ(s["num_lane_segments"], 71);
      EXPECT_EQ(s["num_pedestrian_crossings"], 6);
      EXPECT_EQ(s["num_drivable_areas"], 2);
      EXPECT_EQ(s["has_future"], true);
    }
    if (s["scenario_id"] == "0a0af725-fbc3-41de-b969-3be718f694e2") {
      EXPECT_EQ(s["has_future"], false);
    }
  }
  EXPECT_TRUE(found);
}

}  // namespace
