// Dataset discovery: AV2 trees, single folders and files; broken scenarios are skipped with a
// reason, never fatal.
#include <gtest/gtest.h>

#include <fstream>

#include "jp/av2/dataset.h"
#include "jp/av2/scenario_source.h"
#include "support/shared_dir.h"

namespace jp::av2 {
namespace {

namespace fs = std::filesystem;

// Copies shared scenario folders into <root>/<split>/<id>/.
void copy_shared(const fs::path& root, const std::string& split, int count) {
  int copied = 0;
  for (const auto& dir : jp::testing::shared_scenario_dirs()) {
    if (copied++ == count) break;
    fs::create_directories(root / split);
    fs::copy(dir, root / split / dir.filename(), fs::copy_options::recursive);
  }
}

TEST(Dataset, DiscoversAv2TreeAndSkipsBrokenScenarios) {
  JP_REQUIRE_SHARED();
  const auto root = jp::testing::make_temp_dir("jp-dataset");
  copy_shared(root, "train", 3);
  copy_shared(root, "val", 1);
  // A scenario folder without its map, one with only a map, and one with a corrupt parquet.
  const std::string id_a = "11111111-2222-4333-8444-555555555555";
  fs::create_directories(root / "val" / id_a);
  fs::copy_file(jp::testing::shared_scenario_dirs()[0] /
                    ("scenario_" + jp::testing::shared_scenario_dirs()[0].filename().string() +
                     ".parquet"),
                root / "val" / id_a / ("scenario_" + id_a + ".parquet"));
  const std::string id_b = "11111111-2222-4333-8444-666666666666";
  fs::create_directories(root / "val" / id_b);
  std::ofstream(root / "val" / id_b / ("log_map_archive_" + id_b + ".json")) << "{}";
  const std::string id_c = "11111111-2222-4333-8444-777777777777";
  fs::create_directories(root / "val" / id_c);
  std::ofstream(root / "val" / id_c / ("scenario_" + id_c + ".parquet")) << "PAR1 not really";
  std::ofstream(root / "val" / id_c / ("log_map_archive_" + id_c + ".json")) << "{}";
  fs::create_directories(root / "notes");  // unrelated folder: ignored

  auto index = discover_dataset(root);
  ASSERT_TRUE(index) << index.error();
  EXPECT_EQ(index->scenarios.size(), 5u);  // 3 train + 1 val + the corrupt one (fails at load)
  ASSERT_EQ(index->skipped.size(), 2u);
  EXPECT_NE(index->skipped[0].error.find("log_map_archive_" + id_a + ".json: missing"),
            std::string::npos);
  EXPECT_NE(index->skipped[1].error.find("scenario_" + id_b + ".parquet: missing"),
            std::string::npos);
  int train = 0, loaded = 0, failed = 0;
  for (const auto& files : index->scenarios) {
    train += files.split == "train";
    auto scenario = load_scenario(files);
    if (scenario) {
      ++loaded;
      EXPECT_EQ(scenario->scenario.scenario_id, files.scenario_id);
    } else {
      ++failed;
      EXPECT_NE(scenario.error().find(files.scenario_path.string()), std::string::npos);
    }
  }
  EXPECT_EQ(train, 3);
  EXPECT_EQ(loaded, 4);
  EXPECT_EQ(failed, 1);
}

// ScenarioSource walks the same tree: what loads is visited in order, discovery's incomplete
// folders and the corrupt file are kept as skips with their reasons, a scenario the caller
// rejects is counted as skipped too, and the summary says what the numbers cover.
TEST(ScenarioSource, VisitsWhatLoadsAndCountsEverySkip) {
  JP_REQUIRE_SHARED();
  const auto root = jp::testing::make_temp_dir("jp-source");
  copy_shared(root, "train", 3);
  const std::string id_a = "11111111-2222-4333-8444-555555555555";
  fs::create_directories(root / "train" / id_a);
  std::ofstream(root / "train" / id_a / ("log_map_archive_" + id_a + ".json")) << "{}";
  const std::string id_c = "11111111-2222-4333-8444-777777777777";
  fs::create_directories(root / "train" / id_c);
  std::ofstream(root / "train" / id_c / ("scenario_" + id_c + ".parquet")) << "PAR1 not really";
  std::ofstream(root / "train" / id_c / ("log_map_archive_" + id_c + ".json")) << "{}";

  auto source = ScenarioSource::open(root);
  ASSERT_TRUE(source) << source.error();
  EXPECT_EQ(source->size(), 4);  // 3 real + the corrupt one; the incomplete folder is a skip
  std::vector<std::string> visited;
  ASSERT_TRUE(source->for_each([&](int64_t i, LoadedScenario& loaded) -> Status {
    visited.push_back(loaded.scenario.scenario_id);
    EXPECT_EQ(loaded.scenario.scenario_id, source->files()[static_cast<size_t>(i)].scenario_id);
    if (visited.size() == 2) source->skip(i, "rejected by the caller");
    return {};
  }));
  EXPECT_EQ(visited.size(), 3u);
  EXPECT_EQ(source->num_loaded(), 2);
  ASSERT_EQ(source->skipped().size(), 3u);
  EXPECT_NE(source->skipped()[0].error.find("scenario_" + id_a + ".parquet: missing"),
            std::string::npos);
  EXPECT_EQ(source->skipped()[1].error, "rejected by the caller");  // the 2nd, in path order
  EXPECT_NE(source->skipped()[2].error.find("not a Parquet file"), std::string::npos)
      << source->skipped()[2].error;  // the corrupt one sorts last
  EXPECT_EQ(source->summary().rfind("2 of 5 scenarios (3 skipped; first: ", 0), 0u)
      << source->summary();
  // An error from the visitor stops the walk.
  auto again = ScenarioSource::open(root, {.max_scenarios = 2});
  ASSERT_TRUE(again);
  EXPECT_EQ(again->size(), 2);
  int calls = 0;
  const Status stopped = again->for_each([&](int64_t, LoadedScenario&) -> Status {
    ++calls;
    return Error{"enough"};
  });
  EXPECT_FALSE(stopped);
  EXPECT_EQ(calls, 1);
}

TEST(Dataset, SingleFolderAndSingleFile) {
  JP_REQUIRE_SHARED();
  const auto dir = jp::testing::shared_scenario_dirs().at(0);
  auto index = discover_dataset(dir);
  ASSERT_TRUE(index) << index.error();
  ASSERT_EQ(index->scenarios.size(), 1u);
  EXPECT_EQ(index->scenarios[0].scenario_id, dir.filename().string());
  auto by_file = discover_dataset(index->scenarios[0].scenario_path);
  ASSERT_TRUE(by_file) << by_file.error();
  ASSERT_EQ(by_file->scenarios.size(), 1u);
  EXPECT_EQ(by_file->scenarios[0].map_path, index->scenarios[0].map_path);
}

TEST(Dataset, MismatchedScenarioIdIsAnError) {
  JP_REQUIRE_SHARED();
  const auto root = jp::testing::make_temp_dir("jp-dataset-id");
  const auto src = jp::testing::shared_scenario_dirs().at(0);
  const std::string id = "99999999-2222-4333-8444-555555555555";
  fs::create_directories(root / id);
  fs::copy_file(src / ("scenario_" + src.filename().string() + ".parquet"),
                root / id / ("scenario_" + id + ".parquet"));
  fs::copy_file(src / ("log_map_archive_" + src.filename().string() + ".json"),
                root / id / ("log_map_archive_" + id + ".json"));
  auto index = discover_dataset(root);
  ASSERT_TRUE(index) << index.error();
  ASSERT_EQ(index->scenarios.size(), 1u);
  auto loaded = load_scenario(index->scenarios[0]);
  ASSERT_FALSE(loaded);
  EXPECT_NE(loaded.error().find("does not match the file name"), std::string::npos);
}

TEST(Dataset, UnusableRoots) {
  auto missing = discover_dataset("definitely/not/here");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("definitely/not/here: no such file or folder"), std::string::npos);
  const auto empty = jp::testing::make_temp_dir("jp-dataset-empty");
  auto none = discover_dataset(empty);
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().find("no AV2 scenario found"), std::string::npos);
  std::ofstream(empty / "readme.txt") << "x";
  auto wrong_file = discover_dataset(empty / "readme.txt");
  ASSERT_FALSE(wrong_file);
  EXPECT_NE(wrong_file.error().find("not a scenario_<id>.parquet file"), std::string::npos);
}

}  // namespace
}  // namespace jp::av2
