// `jointpred experiment` through the binary: two paper models (a marginal and a generative one)
// trained for one epoch on a tiny synthetic set, both tables written, a second call loading the
// finished runs, and the errors of bad input.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "support/run_binary.h"
#include "support/shared_dir.h"

namespace {

using jp::testing::RunResult;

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
}

}  // namespace
