// Prediction against the reference (golden city-frame predictions of the reference checkpoint),
// the back-transform, the constant-velocity baseline, checkpoint errors, and the over-fitting
// check of the train/eval issue: training on two real scenes lowers the loss by a large factor
// and beats constant velocity on them.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "jp/av2/dataset.h"
#include "jp/data/cache_builder.h"
#include "jp/eval/metrics.h"
#include "jp/predict/predict_dataset.h"
#include "jp/predict/predictor.h"
#include "jp/scene/simpl_scene.h"
#include "jp/train/trainer.h"
#include "support/shared_dir.h"

namespace jp::predict {
namespace {

std::filesystem::path golden() { return *jp::testing::shared_dir() / "golden"; }

TEST(PredictGolden, NaiveWorldsOfTheReferenceCheckpointMatchTheGoldenCityFramePredictions) {
  JP_REQUIRE_SHARED();
  PredictOptions options;
  options.checkpoint = golden() / "simpl_av2_random_seed0.ckpt";
  options.data = *jp::testing::shared_dir() / "data" / "av2";
  options.worlds = joint::WorldAssembly::kNaive;
  options.threads = 1;
  options.show_progress = false;
  auto result = predict_dataset(options);
  ASSERT_TRUE(result) << result.error();
  ASSERT_EQ(result->forecasts.size(), jp::testing::shared_scenario_dirs().size());
  EXPECT_TRUE(result->skipped.empty());
  for (const auto& f : result->forecasts) {
    SCOPED_TRACE(f.scenario_id);
    std::ifstream in(golden() / "scenes" / (f.scenario_id + ".json"));
    const auto g = nlohmann::json::parse(in);
    ASSERT_EQ(f.track_ids, g["scored_track_ids"].get<std::vector<std::string>>());
    ASSERT_EQ(f.num_worlds, 6);
    double max_err = 0;
    for (int k = 0; k < 6; ++k) {
      EXPECT_NEAR(f.probs[static_cast<size_t>(k)], g["probs_focal"][k].get<double>(), 1e-5);
      for (int a = 0; a < f.num_actors(); ++a) {
        const auto traj = f.trajectory(k, a);
        for (int t = 0; t < 60; ++t) {
          for (int c = 0; c < 2; ++c) {
            max_err = std::max(max_err, std::abs(traj[static_cast<size_t>(2 * t + c)] -
                                                 g["pred_global"][k][a][t][c].get<double>()));
          }
        }
      }
    }
    // Model outputs agree to ~1e-5 in the actor frame; the float64 back-transform keeps that.
    EXPECT_LT(max_err, 1e-3);
    EXPECT_EQ(f.gt.has_value(), g["split"] != "test");
    if (f.gt) {  // ground truth = the parquet's float64 positions
      const auto& gt = g["metrics_input"]["gt"];
      for (int a = 0; a < f.num_actors(); ++a) {
        const auto row = f.gt_trajectory(a);
        EXPECT_EQ(row[0], gt[a][0][0].get<double>());
        EXPECT_EQ(row[119], gt[a][59][1].get<double>());
      }
    }
  }
}

TEST(Predict, ActorToCityInvertsTheSceneAndActorFrames) {
  // Scene frame rotated by 30 degrees at (1000, -500); actor at (3, 4) heading 90 degrees.
  const double angle = M_PI / 6;
  const double orig[2] = {1000.0, -500.0};
  // p_S = (p_W - orig) ROT  <=>  p_W = p_S ROT^T + orig; ROT = R(angle).
  const double rot[4] = {std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle)};
  const float local[4] = {1.0f, 0.0f, 0.0f, 2.0f};  // 1 m ahead; 2 m to the left
  double out[4];
  actor_to_city(local, 2, 3.0, 4.0, 0.0, 1.0, orig, rot, out);
  // Ahead (+x local) = +y scene: (3, 5); left = -x scene: (1, 4).
  auto to_world = [&](double x, double y, double* w) {
    w[0] = rot[0] * x + rot[1] * y + orig[0];
    w[1] = rot[2] * x + rot[3] * y + orig[1];
  };
  double expected[4];
  to_world(3, 5, expected);
  to_world(1, 4, expected + 2);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(out[i], expected[i], 1e-12);
}

TEST(Predict, CheckpointErrorsNameTheFile) {
  const auto dir = jp::testing::make_temp_dir("jp-predict-bad");
  auto missing = load_model(dir / "none.ckpt");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("none.ckpt"), std::string::npos);
  {
    std::ofstream out(dir / "garbage.ckpt");
    out << "not a checkpoint";
  }
  auto garbage = load_model(dir / "garbage.ckpt");
  ASSERT_FALSE(garbage);
  EXPECT_NE(garbage.error().find("garbage.ckpt"), std::string::npos) << garbage.error();
  EXPECT_NE(garbage.error().find("neither"), std::string::npos) << garbage.error();
}

TEST(PredictOverfit, TwoRealScenesLearnedBelowConstantVelocity) {
  JP_REQUIRE_SHARED();
  const auto dirs = jp::testing::shared_scenario_dirs();
  // Two train/val scenes (the third shared scenario is from the test split).
  av2::DatasetIndex index;
  for (const char* id : {"0a1e6f0a-1817-4a98-b02e-db8c9327d151", "194e339a-c8d2-4a0c-bfad-650994edbb2a"}) {
    auto one = av2::discover_dataset(*jp::testing::shared_dir() / "data" / "av2" / id);
    ASSERT_TRUE(one) << one.error();
    index.scenarios.push_back(one->scenarios.front());
  }
  const auto work = jp::testing::make_temp_dir("jp-overfit");
  data::CacheBuildOptions cache_options;
  cache_options.show_progress = false;
  cache_options.threads = 1;
  auto built = data::build_scene_cache(index, work / "cache", cache_options);
  ASSERT_TRUE(built) << built.error();
  ASSERT_EQ(built->scenes, 2);

  auto config = train::load_train_config(
      "", {"model.d_embed=64", "model.n_scene_layer=2", "model.n_scene_head=4", "model.dropout=0",
           "run.epochs=250", "run.batch_size=1", "run.threads=2", "optim.lr=5e-3",
           "optim.decay_epoch=200", "optim.lr_decayed=5e-4", "data.augment=false",
           "run.val_every=1000"});
  ASSERT_TRUE(config) << config.error();
  auto trainer = train::Trainer::create(*config, {work / "cache", {}}, work / "run", false);
  ASSERT_TRUE(trainer) << trainer.error();
  auto summary = (*trainer)->run();
  ASSERT_TRUE(summary) << summary.error();
  const double first = summary->history.front().train_loss;
  const double last = summary->history.back().train_loss;
  std::printf("overfit: loss %.3f -> %.3f\n", first, last);
  // Measured: 2.52 -> 0.53 (about 4.7x) in 500 steps.
  EXPECT_LT(last, first / 4.0);

  PredictOptions options;
  options.checkpoint = work / "run" / train::kLastCheckpointName;
  options.data = work / "scenes";
  std::filesystem::create_directories(options.data);
  for (const auto& s : index.scenarios) {
    std::filesystem::create_directory_symlink(s.dir, options.data / s.dir.filename());
  }
  options.threads = 2;
  options.show_progress = false;
  options.worlds = joint::WorldAssembly::kNaive;
  auto predicted = predict_dataset(options);
  ASSERT_TRUE(predicted) << predicted.error();
  ASSERT_EQ(predicted->forecasts.size(), 2u);
  auto model_metrics = eval::evaluate_forecasts(predicted->forecasts);
  ASSERT_TRUE(model_metrics) << model_metrics.error();
  std::vector<eval::Forecast> cv;
  for (const auto& s : index.scenarios) {
    auto loaded = av2::Scenario::load(s.scenario_path);
    ASSERT_TRUE(loaded);
    cv.push_back(constant_velocity_forecast(*loaded));
  }
  auto cv_metrics = eval::evaluate_forecasts(cv);
  ASSERT_TRUE(cv_metrics) << cv_metrics.error();
  const double ours = model_metrics->aggregate.min_sfde;
  const double baseline = cv_metrics->aggregate.min_sfde;
  std::printf("overfit: minSFDE %.3f m vs constant velocity %.3f m\n", ours, baseline);
  // Measured: 3.85 m vs 5.67 m (0.68). The loss averages over every actor, most of them slow,
  // so the scored actors are fitted last; longer training lowers this further.
  EXPECT_LT(ours, 0.8 * baseline);
}

}  // namespace
}  // namespace jp::predict
