// `jointpred experiment` through the binary: two paper models (a marginal and a generative one)
// trained for one epoch on a tiny synthetic set, both tables written, a second call loading the
// finished runs, and the errors of bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "support/run_binary.h"
#include "support/shared_dir.h"

namespace {

using jp::testing::RunResult;
namespace fs = std::filesystem;

RunResult run(const std::string& args) {
  return jp::testing::run_binary(JP_BINARY, "--log-level warn " + args);
}

std::string read(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const std::string kTiny =
    " --set model.d_embed=16 --set model.n_scene_layer=1 --set model.n_scene_head=2"
    " --set model.cvae_sft_layers=1 --set model.latent_dim=4 --set run.batch_size=4"
    " --set run.epochs=1 --set data.max_train_scenes=8 --threads 1 --sample-repeats 2"
    " --timing-repeats 1";

TEST(Experiment, TrainsEvaluatesTimesAndWritesBothTables) {
  const auto dir = jp::testing::make_temp_dir("jp-experiment");
  const auto synth = run("synth --out " + (dir / "data").string() +
                         " --scenarios 16 --seed 5 --splits train=0.5,val=0.5 --quiet");
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  const std::string configs = (jp::testing::source_dir() / "configs" / "paper").string();
  const std::string base = "experiment --models marginal_recombination,cvae_small_beta --configs " +
                           configs + " --data " + (dir / "data").string() + " --out " +
                           (dir / "out").string();
  const auto first = run(base + kTiny);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_NE(first.out.find("(1) Marginal Recombination"), std::string::npos) << first.out;
  const std::string md = read(dir / "out" / "tables.md");
  for (const char* row : {"Constant velocity", "(1) Marginal Recombination", "(5a) CVAE Small Beta",
                          "(5b) CVAE Small Beta, prior mean first", "(5) CVAE Small Beta",
                          "minSFDE (K=6)", "actorCR (K=6)", "γa"}) {
    EXPECT_NE(md.find(row), std::string::npos) << row << "\n" << md;
  }
  auto j = nlohmann::json::parse(read(dir / "out" / "results.json"));
  ASSERT_EQ(j["table_one"].size(), 4u);  // constant velocity + (1) + (5a) + (5b)
  EXPECT_EQ(j["table_one"][0]["model"], "constant_velocity");
  j["table_one"].erase(0);
  ASSERT_EQ(j["table_two"].size(), 2u);
  EXPECT_EQ(j["runs"][0]["status"], "trained");
  EXPECT_EQ(j["table_one"][1]["minSFDE"]["count"], 2);  // two sampling seeds
  EXPECT_GT(j["table_one"][0]["minSFDE"]["mean"].get<double>(), 0.0);
  EXPECT_EQ(j["table_one"][0]["scenarios"], 8);
  EXPECT_GE(j["table_two"][0]["scenes"].get<int>(), 3);
  EXPECT_GT(j["table_two"][0]["mean_ms"].get<double>(), 0.0);

  // A second call finds the finished runs and does not retrain.
  const auto again = run(base + kTiny);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  const auto j2 = nlohmann::json::parse(read(dir / "out" / "results.json"));
  EXPECT_EQ(j2["runs"][0]["status"], "loaded");
  EXPECT_EQ(j2["table_one"][1]["minSFDE"], j["table_one"][0]["minSFDE"]);
  // Another thread count is the same run (loaded, not retrained).
  std::string two_threads = kTiny;
  two_threads.replace(two_threads.find(" --threads 1"), 12, " --threads 2");
  const auto threads = run(base + two_threads);
  ASSERT_EQ(threads.exit_code, 0) << threads.err;
  EXPECT_EQ(nlohmann::json::parse(read(dir / "out" / "results.json"))["runs"][0]["status"], "loaded");
  // Another configuration in the same folder is refused, not mixed in.
  const auto other = run(base + kTiny + " --set optim.lr=0.01");
  EXPECT_NE(other.exit_code, 0);
  EXPECT_NE(other.err.find("another configuration"), std::string::npos) << other.err;
}

// Warm starts and the second seed: joint_loss starts from the trained SIMPL's weights (recorded
// in its run's configuration with the file's hash), SIMPL is trained again with seed + 1, and
// the consistency columns appear because the interaction preset labels the validation scenes.
TEST(Experiment, WarmStartSecondSeedAndConsistencyColumns) {
  const auto dir = jp::testing::make_temp_dir("jp-experiment-warm");
  const auto synth = run("synth --preset interaction --out " + (dir / "data").string() +
                         " --scenarios 16 --seed 5 --splits train=0.5,val=0.5 --quiet");
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  const std::string base = "experiment --models marginal_recombination,joint_loss --data " +
                           (dir / "data").string() + " --out " + (dir / "out").string() +
                           " --warm-start marginal_recombination --second-seed marginal_recombination";
  const auto first = run(base + kTiny);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  auto j = nlohmann::json::parse(read(dir / "out" / "results.json"));
  ASSERT_EQ(j["runs"].size(), 3u);
  EXPECT_EQ(j["runs"][2]["model"], "marginal_recombination_seed2");
  ASSERT_EQ(j["table_one"].size(), 4u);  // constant velocity, (1), (2), (1) seed 2
  EXPECT_EQ(j["table_one"][3]["row"], "(1) Marginal Recombination, seed 2");
  EXPECT_NE(j["table_one"][3]["minSFDE"]["mean"], j["table_one"][1]["minSFDE"]["mean"]);
  ASSERT_EQ(j["table_two"].size(), 2u);  // the seed repeat is not timed again
  EXPECT_GT(j["table_one"][1]["interaction_scenarios"].get<int>(), 0);
  const std::string md = read(dir / "out" / "tables.md");
  for (const char* part : {"contradictory worlds", "world spread [m]", "## Training",
                           "| marginal_recombination_seed2 | trained | 1 |"}) {
    EXPECT_NE(md.find(part), std::string::npos) << part << "\n" << md;
  }
  // Every Markdown table's separator has as many cells as its header (else it does not render).
  std::istringstream lines(md);
  std::string line, previous;
  int tables = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("|---", 0) == 0) {
      ++tables;
      EXPECT_EQ(std::count(line.begin(), line.end(), '|'),
                std::count(previous.begin(), previous.end(), '|')) << previous << "\n" << line;
    }
    previous = line;
  }
  EXPECT_EQ(tables, 3) << md;  // Table I, training, Table II
  // Six recombined worlds of six marginal modes are apart; the spread is in the JSON too.
  EXPECT_GT(j["table_one"][1]["world_spread_m"]["mean"].get<double>(), 0.0);
  EXPECT_EQ(j["table_one"][0]["world_spread_m"]["mean"].get<double>(), 0.0);  // one CV world
#ifdef JP_TEST_WITH_RENDER
  // Each run's worlds on the same interaction scene, and the training curves of all runs.
  for (const char* figure : {"worlds_marginal_recombination.png", "worlds_joint_loss.png",
                             "worlds_marginal_recombination_seed2.png", "training_curves.png"}) {
    EXPECT_GT(std::filesystem::file_size(dir / "out" / "figures" / figure), 1000u) << figure;
  }
  EXPECT_NE(first.out.find("worlds of scenario"), std::string::npos) << first.out;
#endif
  const std::string joint = read(dir / "out" / "runs" / "joint_loss" / "config.yaml");
  EXPECT_NE(joint.find("runs/marginal_recombination/last.ckpt"), std::string::npos) << joint;
  EXPECT_NE(joint.find("partial: true"), std::string::npos) << joint;
  const std::string simpl = read(dir / "out" / "runs" / "marginal_recombination" / "config.yaml");
  EXPECT_EQ(simpl.find("last.ckpt"), std::string::npos) << simpl;  // the source starts fresh
  // A second call loads all three runs.
  const auto again = run(base + kTiny);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  const auto j2 = nlohmann::json::parse(read(dir / "out" / "results.json"));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(j2["runs"][i]["status"], "loaded") << i;
  // A model that is not listed is refused before any training.
  const auto bad = run("experiment --models joint_loss --data " + (dir / "data").string() +
                       " --out " + (dir / "o2").string() + " --warm-start multi_mlp" + kTiny);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--warm-start multi_mlp"), std::string::npos) << bad.err;
}

// --configs names an embedded folder too: the study's configurations are found from anywhere,
// and a name that is neither a folder nor embedded is one line naming it.
TEST(Experiment, EmbeddedConfigurationFolder) {
  const auto dir = jp::testing::make_temp_dir("jp-experiment-embedded");
  const auto synth = run("synth --preset interaction --out " + (dir / "data").string() +
                         " --scenarios 8 --seed 3 --splits train=0.5,val=0.5 --quiet");
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  const auto study = run("experiment --models anchor_transformer --configs study --data " +
                         (dir / "data").string() + " --out " + (dir / "out").string() + kTiny);
  ASSERT_EQ(study.exit_code, 0) << study.err;
  const std::string config = read(dir / "out" / "runs" / "anchor_transformer" / "config.yaml");
  EXPECT_NE(config.find("decoder: anchor"), std::string::npos) << config;
  EXPECT_NE(config.find("n_fpn_scale: 2"), std::string::npos) << config;  // configs/study/
  const auto missing = run("experiment --models joint_loss --configs nowhere --data " +
                           (dir / "data").string() + " --out " + (dir / "o").string());
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.err.find("--configs nowhere"), std::string::npos) << missing.err;
  EXPECT_EQ(jp::testing::count_lines(missing.err), 1) << missing.err;
}

TEST(Experiment, BadInputIsAOneLineError) {
  const auto dir = jp::testing::make_temp_dir("jp-experiment-bad");
  const std::string configs = (jp::testing::source_dir() / "configs" / "paper").string();
  const auto unknown = run("experiment --models marginal_recombination,transformer_xl --configs " +
                           configs + " --data " + dir.string() + " --out " + (dir / "o").string());
  EXPECT_NE(unknown.exit_code, 0);
  EXPECT_NE(unknown.err.find("transformer_xl"), std::string::npos) << unknown.err;
  EXPECT_EQ(jp::testing::count_lines(unknown.err), 1) << unknown.err;
  const auto no_splits = run("experiment --models joint_loss --configs " + configs + " --data " +
                             dir.string() + " --out " + (dir / "o").string());
  EXPECT_NE(no_splits.exit_code, 0);
  EXPECT_NE(no_splits.err.find("train/ and val/"), std::string::npos) << no_splits.err;
  const auto bad_key = run("experiment --models joint_loss --configs " + configs + " --data " +
                           dir.string() + " --out " + (dir / "o").string() + " --set model.widht=3");
  EXPECT_NE(bad_key.exit_code, 0);
  EXPECT_NE(bad_key.err.find("model.widht"), std::string::npos) << bad_key.err;
  // An unusable device: one line before anything is read or written.
  for (const std::string device : {"cuda", "cuda:7", "tpu", "cuda:x"}) {
    const fs::path out = dir / ("dev-" + std::to_string(device.size()));
    const auto bad = run("experiment --models joint_loss --configs " + configs + " --data " +
                         dir.string() + " --out " + out.string() + " --device " + device);
    // On a machine with a GPU, "cuda" is usable: the run then fails on the missing splits.
    if (device == "cuda" && bad.err.find("--device") == std::string::npos) continue;
    EXPECT_NE(bad.exit_code, 0) << device;
    EXPECT_NE(bad.err.find("--device: device '" + device + "'"), std::string::npos) << bad.err;
    EXPECT_EQ(jp::testing::count_lines(bad.err), 1) << bad.err;
    EXPECT_FALSE(fs::exists(out)) << device;
  }
  // Submissions need a test split.
  const auto synth = run("synth --out " + (dir / "data").string() +
                         " --scenarios 8 --seed 5 --splits train=0.5,val=0.5 --quiet");
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  const auto no_test = run("experiment --models joint_loss --configs " + configs + " --data " +
                           (dir / "data").string() + " --out " + (dir / "o2").string() +
                           " --submissions " + (dir / "subs").string());
  EXPECT_NE(no_test.exit_code, 0);
  EXPECT_NE(no_test.err.find("--submissions needs a test/ split"), std::string::npos)
      << no_test.err;
  EXPECT_FALSE(fs::exists(dir / "subs"));
}

// `--submissions DIR`: every model's multi-world submission for the test split, one per sampling
// seed and variant for a generative model (av2's own reader loads them: tests/peers).
TEST(Experiment, WritesTestSplitSubmissions) {
  const auto dir = jp::testing::make_temp_dir("jp-experiment-subs");
  const auto synth = run("synth --out " + (dir / "data").string() +
                         " --scenarios 20 --seed 5 --splits train=0.4,val=0.4,test=0.2 --quiet");
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  const std::string configs = (jp::testing::source_dir() / "configs" / "paper").string();
  const auto r = run("experiment --models marginal_recombination,cvae_small_beta --configs " +
                     configs + " --data " + (dir / "data").string() + " --out " +
                     (dir / "out").string() + " --submissions " + (dir / "subs").string() + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(read(dir / "out" / "results.json"));
  ASSERT_EQ(j["submissions"].size(), 5u);  // (1) once, (5) a and b with seeds 0 and 1
  std::vector<std::string> names;
  for (const auto& s : j["submissions"]) {
    EXPECT_EQ(s["scenarios"], 4) << s;
    EXPECT_GT(s["rows"].get<int>(), 4 * 6) << s;
    const fs::path file = s["file"].get<std::string>();
    EXPECT_TRUE(fs::is_regular_file(file)) << file;
    names.push_back(file.filename().string());
  }
  EXPECT_EQ(names, (std::vector<std::string>{
                       "marginal_recombination.parquet", "cvae_small_beta_a_seed0.parquet",
                       "cvae_small_beta_a_seed1.parquet", "cvae_small_beta_b_seed0.parquet",
                       "cvae_small_beta_b_seed1.parquet"}));
  // Different seeds draw different worlds.
  EXPECT_NE(read(dir / "subs" / "cvae_small_beta_a_seed0.parquet"),
            read(dir / "subs" / "cvae_small_beta_a_seed1.parquet"));
  EXPECT_NE(r.out.find("test submission of cvae_small_beta (b, seed 1): 4 scenarios"),
            std::string::npos)
      << r.out;
}

}  // namespace
