// `jointpred render` and `jointpred plot-run` as a user runs them, on synthetic scenario files.
#include <gtest/gtest.h>

#include <algorithm>

#include <sys/wait.h>

#include <array>
#include <cstdio>

#include "jp/core/file_util.h"
#include "jp/eval/forecast_json.h"
#include "jp/synth/dataset_writer.h"
#include "support/run_binary.h"
#include "support/shared_dir.h"
#include "test_scenes.h"

namespace {

using jp::testing::RunResult;

RunResult run(const std::string& args) {
  return jp::testing::run_binary(JP_BINARY, args);
}

class RenderCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = jp::testing::make_temp_dir("jp-render-cli-data");
    generated_ = std::make_unique<jp::synth::GeneratedScenario>(jp::testing::synthetic_scene(11));
    ASSERT_TRUE(jp::synth::write_scenario_folder(*generated_, dir_ / "val", false));
    scenario_dir_ = dir_ / "val" / generated_->scenario.scenario_id;
  }
  std::string data() const { return "--data " + scenario_dir_.string(); }

  std::filesystem::path dir_;
  std::filesystem::path scenario_dir_;
  std::unique_ptr<jp::synth::GeneratedScenario> generated_;
};

TEST_F(RenderCli, DrawsSceneWithPredictions) {
  const auto forecast = jp::testing::constant_velocity_forecast(generated_->scenario, 6);
  ASSERT_TRUE(jp::eval::write_forecasts_json(dir_ / "preds.json", std::span(&forecast, 1)));
  const auto fig = dir_ / "worlds.png";
  const auto r = run("render " + data() + " --predictions " + (dir_ / "preds.json").string() +
                     " --out " + fig.string() + " --size 1200x800");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("6 panels"), std::string::npos) << r.out;
  const auto png = jp::testing::decode_png(fig);
  ASSERT_TRUE(png);
  EXPECT_EQ(png->width, 1200);
  EXPECT_EQ(png->height, 800);
  const auto best = run("render " + data() + " --predictions " + (dir_ / "preds.json").string() +
                        " --out " + (dir_ / "best.svg").string() + " --worlds best");
  ASSERT_EQ(best.exit_code, 0) << best.err;
  EXPECT_NE(best.out.find("1 panel)"), std::string::npos) << best.out;
  EXPECT_TRUE(std::filesystem::exists(dir_ / "best.svg"));
}

TEST_F(RenderCli, EmptyForecastListStillDrawsTheScene) {
  ASSERT_TRUE(jp::write_file_atomic(dir_ / "empty.json", "[]\n"));
  const auto fig = dir_ / "scene.png";
  const auto r = run("render " + data() + " --predictions " + (dir_ / "empty.json").string() +
                     " --out " + fig.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto png = jp::testing::decode_png(fig);
  ASSERT_TRUE(png);
  EXPECT_EQ(png->width, 1600);
  EXPECT_EQ(png->height, 1000);
}

// A 0-byte (or blank) predictions file is not a forecast file: one line, no figure.
TEST_F(RenderCli, ZeroBytePredictionFileIsOneLineError) {
  for (const std::string content : {"", " \n\n"}) {
    ASSERT_TRUE(jp::write_file_atomic(dir_ / "zero.json", content));
    const auto fig = dir_ / "zero.png";
    std::filesystem::remove(fig);
    const auto r = run("render " + data() + " --predictions " + (dir_ / "zero.json").string() +
                       " --out " + fig.string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("zero.json: empty file"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(fig));
  }
}

TEST_F(RenderCli, ForecastForUnknownTrackIsOneLineError) {
  auto forecast = jp::testing::constant_velocity_forecast(generated_->scenario, 2);
  forecast.track_ids.back() = "ghost";
  ASSERT_TRUE(jp::eval::write_forecasts_json(dir_ / "ghost.json", std::span(&forecast, 1)));
  const auto fig = dir_ / "ghost.png";
  const auto r = run("render " + data() + " --predictions " + (dir_ / "ghost.json").string() +
                     " --out " + fig.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("track 'ghost' is not in the scenario"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(fig));
}

TEST_F(RenderCli, BadOptionsAreErrors) {
  const auto fig = (dir_ / "x.png").string();
  EXPECT_EQ(run("render " + data() + " --out " + (dir_ / "x.jpg").string()).exit_code, 1);
  EXPECT_EQ(run("render " + data() + " --out " + fig + " --size 10x10").exit_code, 1);
  EXPECT_EQ(run("render " + data() + " --out " + fig + " --worlds many").exit_code, 1);
  EXPECT_EQ(run("render --data " + (dir_ / "missing").string() + " --out " + fig).exit_code, 1);
  // A data set with several scenarios needs --scenario.
  ASSERT_TRUE(jp::synth::write_scenario_folder(jp::testing::synthetic_scene(12), dir_ / "val", false));
  const auto several = run("render --data " + (dir_ / "val").string() + " --out " + fig);
  EXPECT_EQ(several.exit_code, 1);
  EXPECT_NE(several.err.find("--scenario"), std::string::npos) << several.err;
  EXPECT_EQ(run("render --data " + (dir_ / "val").string() + " --scenario " +
                generated_->scenario.scenario_id + " --out " + fig).exit_code, 0);
}

TEST(PlotRunCli, RendersAndRejectsMalformed) {
  const auto dir = jp::testing::make_temp_dir("jp-plot-run");
  const auto good = dir / "run_a";
  std::filesystem::create_directories(good);
  std::string text;
  for (int epoch = 0; epoch < 5; ++epoch) {
    text += "{\"epoch\":" + std::to_string(epoch + 1) +
            ",\"lr\":0.001,\"train_loss\":" + std::to_string(2.0 / (epoch + 1)) +
            ",\"train_cls\":0.1,\"train_reg\":0.2,\"train_yaw\":0.0,\"train_scenes\":10,"
            "\"train_seconds\":1.0,\"validated\":true,\"val_loss\":1.5,\"val_cls\":0.1,"
            "\"val_reg\":0.2,\"val_yaw\":0.0,\"val_scenes\":4,\"val_minade_1\":2.0,"
            "\"val_minfde_1\":4.0,\"val_mr_1\":0.5,\"val_brier_fde_1\":4.5,\"val_minade_k\":0.9,"
            "\"val_minfde_k\":1.5,\"val_mr_k\":0.2,\"val_brier_fde_k\":2.1,\"best\":" +
            (epoch == 4 ? "true" : "false") + "}\n";
  }
  ASSERT_TRUE(jp::write_file_atomic(good / "metrics.jsonl", text));
  const auto bad = dir / "run_bad";
  std::filesystem::create_directories(bad);
  ASSERT_TRUE(jp::write_file_atomic(bad / "metrics.jsonl", text + "{\"epoch\": 6, \"lr\"\n"));

  const auto fig = dir / "curves.png";
  const auto ok = run("plot-run " + good.string() + " " + good.string() + " --out " + fig.string());
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const auto png = jp::testing::decode_png(fig);
  ASSERT_TRUE(png);
  EXPECT_EQ(png->width, 1500);
  EXPECT_EQ(png->height, 900);

  const auto r = run("plot-run " + bad.string() + " --out " + (dir / "bad.png").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("metrics.jsonl:6: not valid JSON"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.png"));
  EXPECT_EQ(run("plot-run " + (dir / "none").string() + " --out " + fig.string()).exit_code, 1);
}

}  // namespace
