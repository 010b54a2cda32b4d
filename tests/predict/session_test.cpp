// jp::Predictor, the library entry point: in-memory scenarios predicted like the data-set path,
// batched calls equal single ones, bad input as error values (never an abort), and concurrent
// calls from several threads giving exactly the sequential results, also for the CVAE's seeded
// samples.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <thread>

#include "jp/data/scene_cache.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/predict/session.h"
#include "jp/scene/simpl_scene.h"
#include "jp/synth/generator.h"
#include "jp/train/trainer.h"
#include "support/shared_dir.h"

namespace jp {
namespace {

namespace fs = std::filesystem;

std::vector<synth::GeneratedScenario> scenarios(int64_t start, int64_t count) {
  synth::GeneratorConfig config;
  config.seed = 11;
  const synth::ScenarioGenerator generator(config);
  std::vector<synth::GeneratedScenario> out;
  for (int64_t i = 0; i < count; ++i) out.push_back(generator.generate(start + i));
  return out;
}

// A model of `overrides` trained for one epoch on 8 synthetic scenes: its last.ckpt.
fs::path trained(const std::string& name, std::vector<std::string> overrides) {
  const fs::path dir = jp::testing::make_temp_dir("jp-session-" + name);
  auto writer = data::CacheWriter::create(dir / "cache", {}, 8, 4);
  EXPECT_TRUE(writer) << writer.error();
  const auto train = scenarios(100, 8);
  for (int64_t i = 0; i < 8; ++i) {
    auto built = scene::build_simpl_scene(train[i].scenario, train[i].map);
    EXPECT_TRUE(built) << built.error();
    EXPECT_TRUE((*writer)->add(i, data::encode_cache_record(*built)));
  }
  EXPECT_TRUE((*writer)->finish());
  for (const char* o : {"model.d_embed=16", "model.n_scene_layer=1", "model.n_scene_head=2",
                        "run.epochs=1", "run.batch_size=4", "run.threads=1"}) {
    overrides.push_back(o);
  }
  auto config = train::load_train_config("", overrides);
  EXPECT_TRUE(config) << config.error();
  auto trainer = train::Trainer::create(*config, {dir / "cache", {}}, dir / "run", false);
  EXPECT_TRUE(trainer) << trainer.error();
  EXPECT_TRUE((*trainer)->run());
  return dir / "run" / train::kLastCheckpointName;
}

const fs::path& simpl_checkpoint() {
  static const fs::path path = trained("simpl", {});
  return path;
}
const fs::path& cvae_checkpoint() {
  static const fs::path path =
      trained("cvae", {"model.kind=cvae", "loss.kind=elbo", "model.cvae_sft_layers=1",
                       "model.latent_dim=4"});
  return path;
}

bool same(const Prediction& a, const Prediction& b) {
  return a.scenario_id == b.scenario_id && a.track_ids == b.track_ids && a.probs == b.probs &&
         a.pred_W == b.pred_W;
}

TEST(Predictor, PredictsInMemoryScenariosSingleOrBatched) {
  auto predictor = Predictor::open(simpl_checkpoint());
  ASSERT_TRUE(predictor) << predictor.error();
  EXPECT_FALSE(predictor->generative());
  EXPECT_FALSE(predictor->joint());
  const auto inputs = scenarios(0, 5);
  std::vector<ScenarioInput> batch;
  for (const auto& s : inputs) batch.push_back({&s.scenario, &s.map});
  const auto batched = predictor->predict(batch);
  ASSERT_EQ(batched.size(), 5u);
  for (size_t i = 0; i < inputs.size(); ++i) {
    auto one = predictor->predict(inputs[i].scenario, inputs[i].map);
    ASSERT_TRUE(one) << one.error();
    ASSERT_TRUE(batched[i]) << batched[i].error();
    EXPECT_EQ(one->scenario_id, inputs[i].scenario.scenario_id);
    EXPECT_EQ(one->num_worlds, 6);
    EXPECT_EQ(one->track_ids.front(), inputs[i].scenario.focal_track_id);
    double sum = 0;
    for (double p : one->probs) sum += p;
    EXPECT_NEAR(sum, 1.0, 1e-9);
    ASSERT_EQ(one->pred_W.size(), batched[i]->pred_W.size());
    double worst = 0;
    for (size_t k = 0; k < one->pred_W.size(); ++k) {
      worst = std::max(worst, std::abs(one->pred_W[k] - batched[i]->pred_W[k]));
    }
    EXPECT_LT(worst, 1e-4) << i;  // batching changes no more than the float rounding
    EXPECT_TRUE(one->gt.has_value());
  }
  WorldsOptions no_gt;
  no_gt.with_gt = false;
  no_gt.num_worlds = 3;
  auto three = predictor->predict(inputs[0].scenario, inputs[0].map, no_gt);
  ASSERT_TRUE(three) << three.error();
  EXPECT_EQ(three->num_worlds, 3);
  EXPECT_FALSE(three->gt.has_value());
}

TEST(Predictor, BadInputIsAnErrorValue) {
  const fs::path dir = jp::testing::make_temp_dir("jp-session-bad");
  auto missing = Predictor::open(dir / "none.ckpt");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("none.ckpt"), std::string::npos) << missing.error();
  std::ofstream(dir / "junk.ckpt") << "junk";
  auto junk = Predictor::open(dir / "junk.ckpt");
  ASSERT_FALSE(junk);
  EXPECT_NE(junk.error().find("junk.ckpt"), std::string::npos) << junk.error();
  PredictorOptions on_tpu;
  on_tpu.device = "tpu";
  auto tpu = Predictor::open(simpl_checkpoint(), on_tpu);
  ASSERT_FALSE(tpu);
  EXPECT_NE(tpu.error().find("device 'tpu'"), std::string::npos) << tpu.error();
  PredictorOptions half;
  half.precision = "fp16";
  auto fp16 = Predictor::open(simpl_checkpoint(), half);
  ASSERT_FALSE(fp16);
  EXPECT_NE(fp16.error().find("precision must be fp32 or bf16, got 'fp16'"), std::string::npos)
      << fp16.error();

  auto predictor = Predictor::open(simpl_checkpoint());
  ASSERT_TRUE(predictor) << predictor.error();
  auto input = scenarios(0, 1).front();
  auto no_focal = input.scenario;
  no_focal.focal_track_id = "nobody";
  auto r1 = predictor->predict(no_focal, input.map);
  ASSERT_FALSE(r1);
  EXPECT_NE(r1.error().find("no focal track"), std::string::npos) << r1.error();
  auto nan = input.scenario;
  nan.tracks.front().states.front().x_W = std::numeric_limits<double>::quiet_NaN();
  auto r2 = predictor->predict(nan, input.map);
  ASSERT_FALSE(r2);
  EXPECT_NE(r2.error().find("non-finite state"), std::string::npos) << r2.error();
  WorldsOptions too_many;
  too_many.assembly = joint::WorldAssembly::kNaive;
  too_many.num_worlds = 9;
  auto r3 = predictor->predict(input.scenario, input.map, too_many);
  ASSERT_FALSE(r3);
  EXPECT_NE(r3.error().find("at most 6 worlds"), std::string::npos) << r3.error();
  // One bad scenario in a batch leaves the others.
  std::vector<ScenarioInput> mixed = {{&input.scenario, &input.map}, {&nan, &input.map},
                                      {&input.scenario, nullptr}};
  auto results = predictor->predict(mixed);
  EXPECT_TRUE(results[0]);
  EXPECT_FALSE(results[1]);
  EXPECT_FALSE(results[2]);
}

// precision "bf16": the GEMMs on bfloat16 inputs where the CPU has AVX512-BF16 (the worlds
// close to fp32's), a one-line error naming the instruction set where it has not.
TEST(Predictor, Bf16PrecisionOnTheCpusThatHaveIt) {
  PredictorOptions options;
  options.precision = "bf16";
  auto bf16 = Predictor::open(simpl_checkpoint(), options);
  if (!models::kernels::isa_supported(models::kernels::KernelIsa::kAvx512Bf16)) {
    ASSERT_FALSE(bf16);
    EXPECT_NE(bf16.error().find("needs a CPU with AVX512-BF16"), std::string::npos) << bf16.error();
    return;
  }
  ASSERT_TRUE(bf16) << bf16.error();
  auto fp32 = Predictor::open(simpl_checkpoint());
  ASSERT_TRUE(fp32) << fp32.error();
  for (const auto& input : scenarios(0, 3)) {
    WorldsOptions naive;  // the model's own modes: no discrete choice between combinations
    naive.assembly = joint::WorldAssembly::kNaive;
    auto a = bf16->predict(input.scenario, input.map, naive);
    auto b = fp32->predict(input.scenario, input.map, naive);
    ASSERT_TRUE(a && b);
    ASSERT_EQ(a->pred_W.size(), b->pred_W.size());
    double dev = 0, scale = 0;
    for (size_t i = 0; i < a->pred_W.size(); ++i) {
      dev = std::max(dev, std::abs(a->pred_W[i] - b->pred_W[i]));
    }
    for (size_t i = 0; i + 1 < b->pred_W.size(); i += 2) {
      scale =
          std::max(scale, std::hypot(b->pred_W[i] - b->pred_W[0], b->pred_W[i + 1] - b->pred_W[1]));
    }
    std::printf("bf16 against fp32: largest difference %.2e m, trajectories' extent %.2f m\n", dev,
                scale);
    EXPECT_GT(dev, 0.0);                                       // the rounding is there
    EXPECT_LT(dev, 2e-3 * scale + 1e-2) << "scale " << scale;  // and only the rounding
  }
}

// Several threads share one Predictor (the documented use): each call with its own seed gets
// the worlds a sequential call with that seed gets, bit for bit.
TEST(Predictor, ConcurrentCallsGiveTheSequentialResults) {
  for (const fs::path* ckpt : {&simpl_checkpoint(), &cvae_checkpoint()}) {
    auto predictor = Predictor::open(*ckpt);
    ASSERT_TRUE(predictor) << predictor.error();
    const auto inputs = scenarios(20, 8);
    std::vector<Prediction> sequential;
    for (size_t i = 0; i < inputs.size(); ++i) {
      WorldsOptions worlds;
      worlds.seed = 1000 + i;
      auto p = predictor->predict(inputs[i].scenario, inputs[i].map, worlds);
      ASSERT_TRUE(p) << p.error();
      sequential.push_back(*p);
    }
    std::vector<std::optional<Prediction>> concurrent(inputs.size());
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t) {
      threads.emplace_back([&, t] {
        for (size_t i = static_cast<size_t>(t); i < inputs.size(); i += 4) {
          WorldsOptions worlds;
          worlds.seed = 1000 + i;
          auto p = predictor->predict(inputs[i].scenario, inputs[i].map, worlds);
          if (p) concurrent[i] = *p;
        }
      });
    }
    for (auto& thread : threads) thread.join();
    for (size_t i = 0; i < inputs.size(); ++i) {
      ASSERT_TRUE(concurrent[i].has_value()) << i;
      EXPECT_TRUE(same(*concurrent[i], sequential[i])) << ckpt->string() << " scenario " << i;
    }
    if (predictor->generative()) {  // the seed matters: another seed, other worlds
      WorldsOptions other;
      other.seed = 7;
      auto p = predictor->predict(inputs[0].scenario, inputs[0].map, other);
      ASSERT_TRUE(p);
      EXPECT_FALSE(same(*p, sequential[0]));
    }
  }
}

}  // namespace
}  // namespace jp
