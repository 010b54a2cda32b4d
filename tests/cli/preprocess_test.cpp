// `jointpred preprocess` as a user runs it: .pt exports against the golden reference files (read
// back with LibTorch's own torch::pickle_load, as a third-party reader), model outputs from the
// reference checkpoint, a cache that the data layer reads, broken scenarios skipped with the
// reason, and one-line errors for bad options.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <torch/serialize.h>
#include <torch/torch.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "jp/data/pt_export.h"
#include "jp/data/collate.h"
#include "jp/data/scene_dataset.h"
#include "support/run_binary.h"
#include "support/shared_dir.h"

namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

using jp::testing::RunResult;

RunResult run(const std::string& args) {
  return jp::testing::run_binary(JP_BINARY, args);
}

using jp::testing::count_lines;

std::map<std::string, torch::Tensor> pickle_load_dict(const fs::path& path) {
  const std::string bytes = read_text(path);
  const auto dict = torch::pickle_load(std::vector<char>(bytes.begin(), bytes.end())).toGenericDict();
  std::map<std::string, torch::Tensor> out;
  for (const auto& item : dict) out.emplace(item.key().toStringRef(), item.value().toTensor());
  return out;
}

double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.numel() == 0 && b.numel() == 0) return 0.0;
  return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

fs::path av2_root() { return *jp::testing::shared_dir() / "data" / "av2"; }
fs::path golden_dir() { return *jp::testing::shared_dir() / "golden"; }

// A tree with `good` real scenario folders (copied) and one folder whose parquet is garbage.
fs::path tree_with_broken_scenario(size_t good, std::string* broken_id) {
  const fs::path root = jp::testing::make_temp_dir("jp-preprocess-tree");
  const auto dirs = jp::testing::shared_scenario_dirs();
  for (size_t i = 0; i < std::min(good, dirs.size()); ++i) {
    fs::copy(dirs[i], root / dirs[i].filename(), fs::copy_options::recursive);
  }
  *broken_id = "11111111-2222-4333-8444-555555555555";
  fs::create_directories(root / *broken_id);
  std::ofstream(root / *broken_id / ("scenario_" + *broken_id + ".parquet")) << "PAR1garbagePAR1";
  std::ofstream(root / *broken_id / ("log_map_archive_" + *broken_id + ".json")) << "{}";
  return root;
}

// The preprocessing keys the issue names, and every other key both files have, match the golden
// arrays: floats within 1e-5, integers and booleans exactly.
void expect_scene_matches_golden(const std::map<std::string, torch::Tensor>& ours,
                                 const std::map<std::string, torch::Tensor>& golden,
                                 const std::string& id) {
  for (const char* key : {"orig", "rot", "trajs_ctrs", "trajs_vecs", "lane_ctrs", "lane_vecs",
                          "ACTORS", "LANES", "RPE"}) {
    EXPECT_TRUE(ours.count(key)) << id << ": missing " << key;
  }
  int compared = 0;
  for (const auto& [key, tensor] : ours) {
    const auto it = golden.find(key);
    if (it == golden.end() || key.rfind("out_", 0) == 0) continue;
    const torch::Tensor& ref = it->second;
    ASSERT_EQ(tensor.sizes().vec(), ref.sizes().vec()) << id << " " << key;
    EXPECT_EQ(tensor.scalar_type(), ref.scalar_type()) << id << " " << key;
    if (torch::isFloatingType(ref.scalar_type())) {
      EXPECT_LE(max_abs_diff(tensor, ref), 1e-5) << id << " " << key;
    } else {
      EXPECT_TRUE(torch::equal(tensor.to(torch::kInt64), ref.to(torch::kInt64))) << id << " " << key;
    }
    ++compared;
  }
  EXPECT_GE(compared, 9) << id;
}

TEST(PreprocessCli, ExportPtMatchesGoldenScenes) {
  JP_REQUIRE_SHARED();
  const fs::path out = jp::testing::make_temp_dir("jp-export") / "pt";
  const auto result = run("preprocess --threads 2 --data " + av2_root().string() +
                          " --export-pt " + out.string());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto dirs = jp::testing::shared_scenario_dirs();
  ASSERT_FALSE(dirs.empty());
  EXPECT_NE(result.out.find("preprocessed " + std::to_string(dirs.size()) + " of " +
                            std::to_string(dirs.size())),
            std::string::npos)
      << result.out;
  bool saw_test_split = false;
  for (const auto& dir : dirs) {
    const std::string id = dir.filename().string();
    SCOPED_TRACE(id);
    const auto ours = pickle_load_dict(out / (id + ".pt"));
    const auto golden = pickle_load_dict(golden_dir() / "scenes" / (id + ".pt"));
    expect_scene_matches_golden(ours, golden, id);
    EXPECT_FALSE(ours.count("out_cls")) << "model outputs without --checkpoint";
    if (golden.at("TRAJS_POS_FUT").size(1) == 0) saw_test_split = true;

    const auto json = nlohmann::json::parse(read_text(out / (id + ".json")));
    const auto golden_json = nlohmann::json::parse(read_text(golden_dir() / "scenes" / (id + ".json")));
    EXPECT_EQ(json.at("track_ids"), golden_json.at("track_ids"));
    EXPECT_EQ(json.at("track_ids").size(), static_cast<size_t>(ours.at("ACTORS").size(0)));
    EXPECT_EQ(json.at("track_ids").at(0), golden_json.at("focal_track_id"));
  }
  EXPECT_TRUE(saw_test_split) << "the shared scenarios include a test-split scenario";
}

TEST(PreprocessCli, CheckpointOutputsMatchGolden) {
  JP_REQUIRE_SHARED();
  const fs::path out = jp::testing::make_temp_dir("jp-export-ckpt") / "pt";
  const auto result =
      run("preprocess --threads 2 --data " + av2_root().string() + " --export-pt " + out.string() +
          " --checkpoint " + (golden_dir() / "simpl_av2_random_seed0.ckpt").string());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto dirs = jp::testing::shared_scenario_dirs();
  ASSERT_FALSE(dirs.empty());
  for (const auto& dir : dirs) {
    const std::string id = dir.filename().string();
    SCOPED_TRACE(id);
    const auto ours = pickle_load_dict(out / (id + ".pt"));
    const auto golden = pickle_load_dict(golden_dir() / "scenes" / (id + ".pt"));
    expect_scene_matches_golden(ours, golden, id);
    for (const char* key : {"out_cls", "out_reg", "out_vel", "out_param"}) {
      ASSERT_TRUE(ours.count(key)) << key;
      const auto& ref = golden.at(key);
      ASSERT_EQ(ours.at(key).sizes().vec(), ref.sizes().vec()) << key;
      EXPECT_EQ(ours.at(key).scalar_type(), torch::kFloat32) << key;
      EXPECT_LE(max_abs_diff(ours.at(key), ref), 1e-4) << key;
    }
  }
}

TEST(PreprocessCli, CacheIsReadByTheDataLayer) {
  JP_REQUIRE_SHARED();
  const fs::path cache = jp::testing::make_temp_dir("jp-cache") / "cache";
  const auto result = run("preprocess --threads 2 --shard-size 3 --data " + av2_root().string() +
                          " --out " + cache.string());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  auto dataset = jp::data::SceneDataset::open(cache);
  ASSERT_TRUE(dataset) << dataset.error();
  const auto dirs = jp::testing::shared_scenario_dirs();
  ASSERT_EQ(dataset->size(), static_cast<int64_t>(dirs.size()));
  EXPECT_TRUE(dataset->skipped().empty());
  std::set<std::string> ids;
  for (int64_t i = 0; i < dataset->size(); ++i) {
    auto scene = dataset->get(i);
    ASSERT_TRUE(scene) << scene.error();
    ids.insert(scene->scenario_id);
    SCOPED_TRACE(scene->scenario_id);
    const auto golden = pickle_load_dict(golden_dir() / "scenes" / (scene->scenario_id + ".pt"));
    EXPECT_LE(max_abs_diff(scene->actors, golden.at("ACTORS")), 1e-5);
    EXPECT_LE(max_abs_diff(scene->lanes, golden.at("LANES")), 1e-5);
    EXPECT_LE(max_abs_diff(jp::data::scene_rpe(*scene), golden.at("RPE")), 1e-5);
    EXPECT_EQ(scene->has_future, golden.at("TRAJS_POS_FUT").size(1) > 0);
  }
  for (const auto& dir : dirs) EXPECT_TRUE(ids.count(dir.filename().string())) << dir;
}

TEST(PreprocessCli, BrokenScenarioIsSkippedAndCounted) {
  JP_REQUIRE_SHARED();
  std::string broken_id;
  const fs::path tree = tree_with_broken_scenario(2, &broken_id);
  const fs::path cache = jp::testing::make_temp_dir("jp-cache-broken") / "cache";
  const auto result = run("preprocess --threads 2 --data " + tree.string() + " --out " +
                          cache.string());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.out.find("preprocessed 2 of 3 scenarios"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("skipped 1:"), std::string::npos) << result.out;
  // The summary line names the scenario and the file that is broken.
  const auto line_start = result.out.find("  " + broken_id + ": ");
  ASSERT_NE(line_start, std::string::npos) << result.out;
  const std::string line =
      result.out.substr(line_start, result.out.find('\n', line_start) - line_start);
  EXPECT_NE(line.find("scenario_" + broken_id + ".parquet"), std::string::npos) << line;

  auto dataset = jp::data::SceneDataset::open(cache);
  ASSERT_TRUE(dataset) << dataset.error();
  EXPECT_EQ(dataset->size(), 2);
  ASSERT_EQ(dataset->skipped().size(), 1u);
  EXPECT_EQ(dataset->skipped()[0].scenario_id, broken_id);
  EXPECT_FALSE(dataset->skipped()[0].reason.empty());

  // The export mode skips it the same way and writes the others.
  const fs::path pt = jp::testing::make_temp_dir("jp-export-broken") / "pt";
  const auto exported = run("preprocess --threads 1 --data " + tree.string() + " --export-pt " +
                            pt.string());
  ASSERT_EQ(exported.exit_code, 0) << exported.err;
  EXPECT_NE(exported.out.find("skipped 1:"), std::string::npos) << exported.out;
  EXPECT_FALSE(fs::exists(pt / (broken_id + ".pt")));
  int written = 0;
  for (const auto& entry : fs::directory_iterator(pt)) written += entry.path().extension() == ".pt";
  EXPECT_EQ(written, 2);
}

TEST(PreprocessCli, OnlyBrokenScenariosFail) {
  std::string broken_id;
  const fs::path tree = tree_with_broken_scenario(0, &broken_id);
  const fs::path cache = jp::testing::make_temp_dir("jp-cache-none") / "cache";
  const auto result = run("preprocess --data " + tree.string() + " --out " + cache.string());
  EXPECT_NE(result.exit_code, 0);
  EXPECT_NE(result.out.find("preprocessed 0 of 1"), std::string::npos) << result.out;
}

// A CommandError: exactly one line on stderr, "jointpred: <message>", exit code 1.
void expect_one_line_error(const RunResult& result, const std::string& must_contain) {
  EXPECT_EQ(result.exit_code, 1) << result.err;
  EXPECT_EQ(count_lines(result.err), 1) << result.err;
  EXPECT_EQ(result.err.rfind("jointpred: ", 0), 0u) << result.err;
  EXPECT_NE(result.err.find(must_contain), std::string::npos) << result.err;
}

TEST(PreprocessCli, BadOptionsGiveOneLineErrors) {
  const fs::path dir = jp::testing::make_temp_dir("jp-preprocess-bad");
  const std::string data = "--data " + (dir / "missing").string();

  expect_one_line_error(run("preprocess " + data), "exactly one of --out CACHE and --export-pt");
  expect_one_line_error(
      run("preprocess " + data + " --out " + (dir / "a").string() + " --export-pt " +
          (dir / "b").string()),
      "exactly one of --out CACHE and --export-pt");
  expect_one_line_error(run("preprocess " + data + " --out " + (dir / "a").string() +
                            " --checkpoint x.ckpt"),
                        "--checkpoint needs --export-pt");
  expect_one_line_error(run("preprocess " + data + " --out " + (dir / "a").string()),
                        (dir / "missing").string());

  // Parse errors: non-zero exit, one line naming the option.
  const std::vector<std::pair<std::string, std::string>> parse_errors = {
      {"preprocess --out x", "--data"},
      {"preprocess " + data + " --out x --threads -2", "--threads"},
      {"preprocess " + data + " --out x --threads many", "--threads"},
      {"preprocess " + data + " --out x --shard-size 0", "--shard-size"},
      {"preprocess " + data + " --out x --future sometimes", "--future"},
      {"preprocess " + data + " --bogus", "--bogus"}};
  for (const auto& [args, option] : parse_errors) {
    const auto result = run(args);
    EXPECT_NE(result.exit_code, 0) << args;
    EXPECT_EQ(count_lines(result.err), 1) << args << "\n" << result.err;
    EXPECT_EQ(result.err.rfind("jointpred: ", 0), 0u) << result.err;
    EXPECT_NE(result.err.find(option), std::string::npos) << args << "\n" << result.err;
    EXPECT_TRUE(result.out.empty()) << args;
  }
}

TEST(PreprocessCli, BadCheckpointsNameFileAndKeys) {
  const fs::path dir = jp::testing::make_temp_dir("jp-preprocess-ckpt");
  const std::string prefix = "preprocess --data " + (dir / "nodata").string() + " --export-pt " +
                             (dir / "pt").string() + " --checkpoint ";

  expect_one_line_error(run(prefix + (dir / "none.ckpt").string()),
                        (dir / "none.ckpt").string());

  std::ofstream(dir / "garbage.ckpt") << "not a zip archive";
  expect_one_line_error(run(prefix + (dir / "garbage.ckpt").string()),
                        (dir / "garbage.ckpt").string());

  // A plain {name: tensor} file with a wrong shape, a missing key and an extra key.
  const auto bytes = jp::data::encode_pt({{"actor_net.groups.0.0.conv1.weight", torch::zeros({2, 2})},
                                          {"no.such.parameter", torch::zeros({3})}});
  std::ofstream(dir / "wrong.pt", std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  const auto result = run(prefix + (dir / "wrong.pt").string());
  expect_one_line_error(result, (dir / "wrong.pt").string());
  EXPECT_NE(result.err.find("missing keys: "), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("unexpected keys: no.such.parameter"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("shape mismatch: actor_net.groups.0.0.conv1.weight"), std::string::npos)
      << result.err;
}

}  // namespace
