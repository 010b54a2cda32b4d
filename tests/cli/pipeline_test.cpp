// The marginal pipeline through the binary, as the README shows it: synth -> train (and resume)
// -> predict (JSON + submission) -> eval, plus the one-line errors of bad input.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

#include "support/run_binary.h"
#include "support/shared_dir.h"

namespace {

using jp::testing::RunResult;

RunResult run(const std::string& args) {
  return jp::testing::run_binary(JP_BINARY, "--log-level warn " + args);
}

int64_t lines(const std::string& text) { return jp::testing::count_lines(text); }

const std::string kTiny =
    " --set model.d_embed=16 --set model.n_scene_layer=1 --set model.n_scene_head=2"
    " --set run.batch_size=4 --set run.threads=1 --set data.max_train_scenes=8";

class Pipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(jp::testing::make_temp_dir("jp-pipeline"));
    const auto synth = run("synth --out " + (*dir_ / "data").string() +
                           " --scenarios 20 --seed 11 --splits train=0.6,val=0.2,test=0.2 --quiet");
    ASSERT_EQ(synth.exit_code, 0) << synth.err;
  }
  static std::filesystem::path* dir_;
  static std::string path(const char* name) { return (*dir_ / name).string(); }
};
std::filesystem::path* Pipeline::dir_ = nullptr;

TEST_F(Pipeline, TrainResumePredictEvaluate) {
  const std::string config = (jp::testing::source_dir() / "configs" / "simpl_small.yaml").string();
  auto first = run("train --config " + config + " --data " + path("data") + " --out " + path("run") +
                   kTiny + " --set run.epochs=1");
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_NE(first.out.find("trained 1 epochs"), std::string::npos) << first.out;
  // Continue the same run to two epochs.
  auto resumed = run("train --resume --data " + path("data") + " --out " + path("run") +
                     " --set run.epochs=2");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.out.find("trained 2 epochs"), std::string::npos) << resumed.out;
  std::ifstream metrics(*dir_ / "run" / "metrics.jsonl");
  int epochs = 0;
  for (std::string line; std::getline(metrics, line);) {
    const auto j = nlohmann::json::parse(line);
    ++epochs;
    EXPECT_EQ(j["epoch"].get<int>(), epochs);  // epochs count from 1 in files, as in logs
  }
  EXPECT_EQ(epochs, 2);
  // A run folder is not overwritten by accident.
  auto again = run("train --config " + config + " --data " + path("data") + " --out " + path("run"));
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_EQ(lines(again.err), 1) << again.err;
  EXPECT_NE(again.err.find("--resume"), std::string::npos);

  const std::string ckpt = path("run") + "/best.ckpt";
  auto predicted = run("predict --checkpoint " + ckpt + " --data " + path("data") + "/val --out " +
                       path("pred.json") + " --submission multi --threads 1");
  ASSERT_EQ(predicted.exit_code, 0) << predicted.err;
  std::ifstream in(path("pred.json"));
  const auto forecasts = nlohmann::json::parse(in);
  ASSERT_EQ(forecasts.size(), 4u);
  for (const auto& f : forecasts) {
    ASSERT_EQ(f["pred"].size(), 6u);
    ASSERT_EQ(f["probs"].size(), 6u);
    ASSERT_EQ(f["pred"][0].size(), f["track_ids"].size());
    ASSERT_EQ(f["pred"][0][0].size(), 60u);
    EXPECT_FALSE(f.contains("gt"));
  }
  EXPECT_TRUE(std::filesystem::exists(*dir_ / "pred.parquet"));
  auto cat = run("parquet-cat " + path("pred.parquet") + " --columns scenario_id,probability");
  ASSERT_EQ(cat.exit_code, 0) << cat.err;
  EXPECT_EQ(cat.out.rfind("scenario_id,probability\n", 0), 0u) << cat.out.substr(0, 80);

  auto evaluated = run("eval --predictions " + path("pred.json") + " --data " + path("data") +
                       "/val --json " + path("metrics.json"));
  ASSERT_EQ(evaluated.exit_code, 0) << evaluated.err;
  EXPECT_NE(evaluated.out.find("minSFDE"), std::string::npos);
  std::ifstream mj(path("metrics.json"));
  const auto m = nlohmann::json::parse(mj);
  EXPECT_EQ(m["aggregate"]["num_scenarios"].get<int>(), 4);
  EXPECT_GT(m["aggregate"]["multi_world"]["minSFDE"].get<double>(), 0.0);
  auto direct = run("eval --checkpoint " + ckpt + " --data " + path("data") + "/val --threads 1");
  ASSERT_EQ(direct.exit_code, 0) << direct.err;
  // Same model, same worlds: the same table.
  EXPECT_EQ(direct.out.substr(direct.out.find('\n')), evaluated.out.substr(evaluated.out.find('\n')));

  // Predictions for a scenario that is not in the data, and with the wrong number of steps.
  auto edited = forecasts;
  edited[0]["scenario_id"] = "00000000-0000-4000-8000-000000000000";
  std::ofstream(path("unknown.json")) << edited.dump();
  auto unknown = run("eval --predictions " + path("unknown.json") + " --data " + path("data") + "/val");
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_EQ(lines(unknown.err), 1) << unknown.err;
  EXPECT_NE(unknown.err.find("not in"), std::string::npos) << unknown.err;
  auto short_pred = forecasts;
  short_pred[1]["pred"][0][0].erase(0);
  std::ofstream(path("short.json")) << short_pred.dump();
  auto bad_t = run("eval --predictions " + path("short.json") + " --data " + path("data") + "/val");
  EXPECT_EQ(bad_t.exit_code, 1);
  EXPECT_EQ(lines(bad_t.err), 1) << bad_t.err;
  EXPECT_NE(bad_t.err.find("short.json"), std::string::npos) << bad_t.err;
}

TEST_F(Pipeline, BadInputGivesOneLineErrors) {
  const std::string config = (jp::testing::source_dir() / "configs" / "simpl_small.yaml").string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"train --data " + path("data") + " --out " + path("r1"), "--config"},
      {"train --config " + config + " --data " + path("nothing") + " --out " + path("r2"), "nothing"},
      {"train --config " + config + " --data " + path("data") + " --out " + path("r3") +
           " --set model.d_embd=4", "model.d_embd"},
      {"train --resume --data " + path("data") + " --out " + path("r4"), "last.ckpt"},
      {"predict --checkpoint " + path("none.ckpt") + " --data " + path("data") + " --out " +
           path("p.json"), "none.ckpt"},
      {"eval --data " + path("data"), "--predictions"},
  };
  for (const auto& [args, needle] : cases) {
    const auto result = run(args);
    EXPECT_EQ(result.exit_code, 1) << args;
    EXPECT_EQ(lines(result.err), 1) << args << "\n" << result.err;
    EXPECT_NE(result.err.find(needle), std::string::npos) << args << "\n" << result.err;
  }
}

}  // namespace
