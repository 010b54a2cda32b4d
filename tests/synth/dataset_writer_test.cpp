// The data set writer: option parsing, split counts, byte-identical output for a seed whatever
// the thread count, and the round trip through our own reader (src/jp/av2): every loaded
// scenario equals what the generator made, every map parses and yields centerlines, the test
// split carries no future rows.
#include "jp/core/dir_lock.h"
#include "jp/synth/dataset_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include "jp/av2/dataset.h"
#include "jp/av2/scenario_summary.h"
#include "support/shared_dir.h"

namespace jp::synth {
namespace {

namespace fs = std::filesystem;

// Relative path -> file contents of every regular file under root: the data set (the writer's
// lock file, core/dir_lock.h, is not part of it).
std::map<std::string, std::string> read_tree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (!entry.is_regular_file() || entry.path().filename() == jp::kDirLockName) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    files[fs::relative(entry.path(), root).generic_string()] =
        std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return files;
}

DatasetConfig small_config(const fs::path& out, uint64_t seed, int threads) {
  DatasetConfig config;
  config.out_dir = out;
  config.num_scenarios = 20;
  config.splits = {0.6, 0.2, 0.2};
  config.generator.seed = seed;
  config.threads = threads;
  config.show_progress = false;
  return config;
}

TEST(SynthDataset, ParsesSplitFractions) {
  auto splits = parse_split_fractions("train=0.8,val=0.1,test=0.1");
  ASSERT_TRUE(splits) << splits.error();
  EXPECT_DOUBLE_EQ(splits->train, 0.8);
  EXPECT_DOUBLE_EQ(splits->val, 0.1);
  EXPECT_DOUBLE_EQ(splits->test, 0.1);
  splits = parse_split_fractions("test=1");
  ASSERT_TRUE(splits) << splits.error();
  EXPECT_DOUBLE_EQ(splits->train, 0.0);
  EXPECT_DOUBLE_EQ(splits->test, 1.0);
  for (const char* bad : {"train=0.8,val=0.1", "train=0.5,train=0.5", "dev=1", "train", "train=x",
                          "train=-0.5,test=1.5", ""}) {
    const auto parsed = parse_split_fractions(bad);
    ASSERT_FALSE(parsed) << bad;
    EXPECT_EQ(parsed.error().find('\n'), std::string::npos);
    EXPECT_NE(parsed.error().find("--splits"), std::string::npos) << parsed.error();
  }
}

TEST(SynthDataset, ParsesLayoutLists) {
  auto layouts = parse_layout_list("merge, intersection");
  ASSERT_TRUE(layouts) << layouts.error();
  ASSERT_EQ(layouts->size(), 2u);
  EXPECT_EQ((*layouts)[0], LayoutKind::kMerge);
  EXPECT_EQ((*layouts)[1], LayoutKind::kIntersection);
  for (int kind = 0; kind < kNumLayoutKinds; ++kind) {
    const auto name = to_string(static_cast<LayoutKind>(kind));
    EXPECT_EQ(parse_layout_kind(name), static_cast<LayoutKind>(kind)) << name;
  }
  for (const char* bad : {"roundabout", "merge,merge", "", "merge,"}) {
    const auto parsed = parse_layout_list(bad);
    ASSERT_FALSE(parsed) << bad;
    EXPECT_NE(parsed.error().find("--layouts"), std::string::npos) << parsed.error();
  }
}

TEST(SynthDataset, SplitCountsSumToTheTotal) {
  for (int64_t n : {1, 2, 3, 10, 40, 97, 1000}) {
    const auto counts = split_counts(n, {0.8, 0.1, 0.1});
    EXPECT_EQ(counts[0] + counts[1] + counts[2], n) << n;
    EXPECT_LE(std::abs(static_cast<double>(counts[0]) - 0.8 * static_cast<double>(n)), 1.0) << n;
  }
  const auto counts = split_counts(10, {0.8, 0.1, 0.1});
  EXPECT_EQ(counts[0], 8);
  EXPECT_EQ(counts[1], 1);
  EXPECT_EQ(counts[2], 1);
}

TEST(SynthDataset, RejectsBadConfig) {
  DatasetConfig config = small_config(jp::testing::make_temp_dir("jp-synth-bad"), 1, 1);
  config.num_scenarios = 0;
  EXPECT_FALSE(write_dataset(config));
  config.num_scenarios = 3;
  config.threads = 0;
  EXPECT_FALSE(write_dataset(config));
  config.threads = 1;
  config.splits = {0.5, 0.1, 0.1};
  EXPECT_FALSE(write_dataset(config));
}

TEST(SynthDataset, OutputFolderThatIsAFileIsAnError) {
  const fs::path dir = jp::testing::make_temp_dir("jp-synth-file");
  const fs::path file = dir / "occupied";
  std::ofstream(file) << "x";
  const auto summary = write_dataset(small_config(file, 1, 1));
  ASSERT_FALSE(summary);
  EXPECT_NE(summary.error().find("occupied"), std::string::npos) << summary.error();
}

TEST(SynthDataset, SameSeedSameBytesWhateverTheThreads) {
  const fs::path root = jp::testing::make_temp_dir("jp-synth-det");
  const auto one = write_dataset(small_config(root / "one", 11, 1));
  ASSERT_TRUE(one) << one.error();
  const auto three = write_dataset(small_config(root / "three", 11, 3));
  ASSERT_TRUE(three) << three.error();
  const auto other = write_dataset(small_config(root / "other", 12, 2));
  ASSERT_TRUE(other) << other.error();
  const auto files_one = read_tree(root / "one");
  const auto files_three = read_tree(root / "three");
  EXPECT_EQ(files_one.size(), 41u);  // 20 scenarios x (parquet + json) + synth.json
  EXPECT_TRUE(files_one == files_three) << "threads changed the bytes written";
  EXPECT_EQ(one->rows, three->rows);
  EXPECT_EQ(one->bytes, three->bytes);
  const auto files_other = read_tree(root / "other");
  EXPECT_FALSE(files_one == files_other);
  EXPECT_EQ(one->scenarios_per_split[0], 12);
  EXPECT_EQ(one->scenarios_per_split[1], 4);
  EXPECT_EQ(one->scenarios_per_split[2], 4);
  int64_t bytes = 0;
  for (const auto& [path, contents] : files_one) {
    if (path != kDatasetManifestName) bytes += static_cast<int64_t>(contents.size());
  }
  EXPECT_EQ(one->bytes, bytes);
  // Writing again into the same folder replaces it with the same bytes.
  ASSERT_TRUE(write_dataset(small_config(root / "one", 11, 2)));
  EXPECT_TRUE(read_tree(root / "one") == files_three);
}

TEST(SynthDataset, OutputFolderOfAnotherDataSetIsRefusedUntouched) {
  const fs::path root = jp::testing::make_temp_dir("jp-synth-other");
  ASSERT_TRUE(write_dataset(small_config(root / "a", 11, 2)));
  const auto before = read_tree(root / "a");
  const auto manifest = inspect_output_folder(root / "a");
  ASSERT_TRUE(manifest) << manifest.error();
  EXPECT_TRUE(manifest->synth_dataset);
  EXPECT_TRUE(manifest->complete);
  EXPECT_EQ(manifest->identity, dataset_identity(small_config(root / "a", 11, 1)));
  // Another seed, another count, another preset: refused, nothing changed.
  DatasetConfig fewer = small_config(root / "a", 11, 1);
  fewer.num_scenarios = 10;  // would leave 10 stale scenarios of the first set behind
  DatasetConfig interaction = small_config(root / "a", 11, 1);
  interaction.generator = preset_config("interaction", 11).value();
  for (const DatasetConfig& config : {small_config(root / "a", 12, 1), fewer, interaction}) {
    const auto refused = write_dataset(config);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.error().find("holds another synthetic data set (20 scenarios, seed 11"),
              std::string::npos)
        << refused.error();
    EXPECT_NE(refused.error().find((root / "a").string()), std::string::npos) << refused.error();
  }
  EXPECT_TRUE(read_tree(root / "a") == before);
  // A folder with other files (no synth.json) is refused without a lock file left in it.
  fs::create_directories(root / "mine");
  std::ofstream(root / "mine" / "notes.txt") << "keep";
  const auto foreign = write_dataset(small_config(root / "mine", 11, 1));
  ASSERT_FALSE(foreign);
  EXPECT_NE(foreign.error().find("holds files but no synthetic data set"), std::string::npos)
      << foreign.error();
  EXPECT_EQ(std::distance(fs::directory_iterator(root / "mine"), fs::directory_iterator{}), 1);
  // The same configuration with scenarios missing (e.g. an interrupted run) is written again.
  fs::create_directories(root / "b");
  DatasetConfig same = small_config(root / "b", 11, 1);
  ASSERT_TRUE(write_dataset(same));
  fs::remove_all(root / "b" / "train");
  ASSERT_TRUE(write_dataset(same));
  EXPECT_TRUE(read_tree(root / "b") == before);
}

TEST(SynthDataset, RoundTripThroughOurReader) {
  const fs::path root = jp::testing::make_temp_dir("jp-synth-rt");
  const DatasetConfig config = small_config(root, 21, 2);
  const auto summary = write_dataset(config);
  ASSERT_TRUE(summary) << summary.error();

  const auto index = av2::discover_dataset(root);
  ASSERT_TRUE(index) << index.error();
  EXPECT_TRUE(index->skipped.empty());
  ASSERT_EQ(index->scenarios.size(), static_cast<size_t>(config.num_scenarios));

  const ScenarioGenerator generator(config.generator);
  const auto counts = split_counts(config.num_scenarios, config.splits);
  std::map<std::string, int64_t> index_of_id;
  for (int64_t i = 0; i < config.num_scenarios; ++i)
    index_of_id[scenario_uuid(config.generator.seed, i)] = i;

  int64_t rows = 0;
  for (const av2::ScenarioFiles& files : index->scenarios) {
    SCOPED_TRACE(files.dir.string());
    auto loaded = av2::load_scenario(files);
    ASSERT_TRUE(loaded) << loaded.error();
    ASSERT_TRUE(index_of_id.contains(files.scenario_id));
    const int64_t i = index_of_id[files.scenario_id];
    const char* expected_split = i < counts[0]               ? "train"
                                 : i < counts[0] + counts[1] ? "val"
                                                             : "test";
    EXPECT_EQ(files.split, expected_split);

    GeneratedScenario generated = generator.generate(i);
    av2::Scenario expected = generated.scenario;
    const bool test_split = files.split == "test";
    if (test_split) strip_future(expected);
    const av2::Scenario& got = loaded->scenario;
    EXPECT_EQ(got.scenario_id, expected.scenario_id);
    EXPECT_EQ(got.city, expected.city);
    EXPECT_EQ(got.focal_track_id, expected.focal_track_id);
    EXPECT_EQ(got.start_timestamp_ns, expected.start_timestamp_ns);
    EXPECT_EQ(got.end_timestamp_ns, expected.end_timestamp_ns);
    EXPECT_EQ(got.num_timestamps, av2::kNumTimesteps);
    EXPECT_EQ(got.num_rows, expected.num_rows);
    EXPECT_EQ(got.has_future(), !test_split);
    ASSERT_EQ(got.tracks.size(), expected.tracks.size());
    for (size_t k = 0; k < got.tracks.size(); ++k) {
      const av2::Track& a = got.tracks[k];
      const av2::Track& b = expected.tracks[k];
      ASSERT_EQ(a.track_id, b.track_id);
      EXPECT_EQ(a.object_type, b.object_type);
      EXPECT_EQ(a.category, b.category);
      ASSERT_EQ(a.states.size(), b.states.size()) << a.track_id;
      for (size_t s = 0; s < a.states.size(); ++s) {
        const av2::ObjectState& x = a.states[s];
        const av2::ObjectState& y = b.states[s];
        ASSERT_TRUE(x.timestep == y.timestep && x.observed == y.observed && x.x_W == y.x_W &&
                    x.y_W == y.y_W && x.heading_W == y.heading_W && x.vx_W == y.vx_W &&
                    x.vy_W == y.vy_W)
            << a.track_id << " state " << s;
        if (test_split) {
          EXPECT_LT(x.timestep, av2::kNumObservedSteps);
        }
      }
    }
    rows += got.num_rows;

    // The map reads back element for element, and every lane yields a finite centerline.
    EXPECT_TRUE(loaded->map == generated.map);
    const av2::StaticMap& map = loaded->map;
    EXPECT_FALSE(map.lane_segments().empty());
    EXPECT_FALSE(map.drivable_areas().empty());
    for (size_t lane = 0; lane < map.lane_segments().size(); ++lane) {
      const av2::Centerline centerline = map.centerline(lane);
      ASSERT_EQ(centerline.points_W.size(), static_cast<size_t>(av2::kNumCenterlinePoints));
      EXPECT_GT(centerline.width_m, 1.0);
      EXPECT_LT(centerline.width_m, 6.0);
      for (const av2::Point3& p : centerline.points_W) {
        ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
      }
    }
    const av2::ScenarioSummary s = av2::summarize(got, map);
    EXPECT_EQ(s.tracks_by_category[3], 1);
  }
  EXPECT_EQ(rows, summary->rows);
}

TEST(SynthDataset, MapsCarryTheAv2Elements) {
  // Over one scenario per layout kind: intersections, crossings, bike/bus lanes, neighbours.
  GeneratorConfig config;
  config.seed = 31;
  int intersection_lanes = 0, crossings = 0, bike_or_bus = 0, neighbours = 0, links = 0;
  int dangling = 0;
  for (int kind = 0; kind < kNumLayoutKinds; ++kind) {
    config.layouts = {static_cast<LayoutKind>(kind)};
    const ScenarioGenerator generator(config);
    for (int64_t index = 0; index < 3; ++index) {
      const GeneratedScenario g = generator.generate(index);
      const av2::StaticMap& map = g.map;
      crossings += static_cast<int>(map.pedestrian_crossings().size());
      for (const av2::LaneSegment& lane : map.lane_segments()) {
        intersection_lanes += lane.is_intersection;
        bike_or_bus += lane.lane_type != av2::LaneType::kVehicle;
        neighbours += lane.left_neighbor_id.has_value() || lane.right_neighbor_id.has_value();
        links += static_cast<int>(lane.successors.size() + lane.predecessors.size());
        EXPECT_GE(lane.left_boundary_W.size(), 2u);
        EXPECT_GE(lane.right_boundary_W.size(), 2u);
        for (int64_t id : lane.successors) dangling += !map.lane_index(id).has_value();
        for (int64_t id : lane.predecessors) dangling += !map.lane_index(id).has_value();
      }
    }
  }
  EXPECT_GT(intersection_lanes, 0);
  EXPECT_GT(crossings, 0);
  EXPECT_GT(bike_or_bus, 0);
  EXPECT_GT(neighbours, 0);
  EXPECT_GT(links, 0);
  EXPECT_EQ(dangling, 0);
}

}  // namespace
}  // namespace jp::synth
