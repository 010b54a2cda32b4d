// Every paper model learns a handful of synthetic scenes through the real trainer, in a budget
// that fits CI. SIMPL's marginal loss over-fits them (the regression falls by a large factor and
// the focal minFDE ends well below constant velocity). The scene-level models and the CVAE must
// fit every actor of a scene with one mode. With plain Adam a step large enough to get far in
// this budget makes them collapse back onto the "stay where you are" predictor of these mostly
// parked scenes; with the gradient norm clipped to 1 they learn steadily (docs/models.md), and
// their regression falls by 3-5x.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>

#include "jp/data/scene_cache.h"
#include "jp/scene/feature_layout.h"
#include "jp/scene/simpl_scene.h"
#include "jp/synth/generator.h"
#include "jp/train/trainer.h"
#include "support/shared_dir.h"

namespace jp::train {
namespace {

constexpr int64_t kScenes = 3;

// `kScenes` synthetic scenes (with futures) in a cache; the same cache trains and validates.
const std::filesystem::path& cache() {
  static const std::filesystem::path dir = [] {
    const auto root = jp::testing::make_temp_dir("jp-overfit-cache");
    synth::GeneratorConfig generator_config;
    generator_config.seed = 21;
    // Small scenes (a straight road, light traffic) keep the many steps the test needs cheap.
    generator_config.layouts = {synth::LayoutKind::kStraight};
    generator_config.min_traffic_level = 0.2;
    generator_config.max_traffic_level = 0.3;
    generator_config.min_pedestrian_level = 0.0;
    generator_config.max_pedestrian_level = 0.1;
    const synth::ScenarioGenerator generator(generator_config);
    scene::SceneOptions options;
    auto writer = data::CacheWriter::create(root, options, kScenes, 4);
    EXPECT_TRUE(writer) << writer.error();
    for (int64_t i = 0; i < kScenes; ++i) {
      const auto generated = generator.generate(i);
      auto built = scene::build_simpl_scene(generated.scenario, generated.map, options);
      EXPECT_TRUE(built) << built.error();
      EXPECT_TRUE((*writer)->add(i, data::encode_cache_record(*built)));
    }
    EXPECT_TRUE((*writer)->finish());
    return root;
  }();
  return dir;
}

// Constant-velocity focal FDE of the cached scenes, from the actor-frame history: the last
// observed velocity carried over the 6 s horizon, against the focal's last future step.
double constant_velocity_fde() {
  auto dataset = data::SceneDataset::open(cache(), {});
  EXPECT_TRUE(dataset) << dataset.error();
  double sum = 0;
  for (int64_t i = 0; i < kScenes; ++i) {
    auto scene = dataset->get(i);
    EXPECT_TRUE(scene) << scene.error();
    // Focal = row 0, in its own frame (origin at its last observed position).
    const auto v = scene->actors[0].select(1, scene->actors.size(2) - 1).narrow(0, scene::kActorVx, 2);
    const auto end = scene->pos_fut[0][59];
    sum += (v * 6.0 - end).norm().item<double>();
  }
  return sum / kScenes;
}

struct Case {
  const char* name;
  std::vector<std::string> set;
  double reg_factor;  // the regression loss must fall by this factor
  double fde_ratio;   // focal minFDE6 must end below this fraction of constant velocity; 0: unchecked
  // Start from the trained marginal SIMPL (partial warm start), as the study trains the CVAE.
  // From the seeded initialisation the CVAE sits on a plateau (loss ~18.8 on these scenes) that
  // Debian's LibTorch 1.13 left within 150 epochs and the PyPI wheel's 2.16 did not (their
  // kernels round differently); warm, it learns on both (at Adam 2e-3: reg 20.97 -> 0.99 and
  // 23.09 -> 3.37).
  bool warm = false;
};

const std::vector<std::string>& common_settings() {
  static const std::vector<std::string> set = {
      "model.d_embed=32", "model.n_scene_head=4",  "model.n_scene_layer=2",
      "model.cvae_sft_layers=1", "model.dropout=0", "data.augment=false",
      "run.batch_size=1", "run.val_every=100000", "run.threads=1", "run.seed=3"};
  return set;
}

const std::vector<std::string> kMarginal = {"loss.kind=simpl", "run.epochs=60", "optim.lr=2e-2",
                                            "optim.decay_epoch=40"};

// The marginal SIMPL of the first case, trained once: the warm start of the `warm` cases.
const std::filesystem::path& marginal_checkpoint() {
  static const std::filesystem::path ckpt = [] {
    auto set = common_settings();
    set.insert(set.end(), kMarginal.begin(), kMarginal.end());
    auto config = load_train_config("", set);
    EXPECT_TRUE(config) << config.error();
    const auto run_dir = jp::testing::make_temp_dir("jp-overfit-warm-start");
    auto trainer = Trainer::create(*config, {cache(), cache()}, run_dir, false);
    EXPECT_TRUE(trainer) << trainer.error();
    auto summary = (*trainer)->run();
    EXPECT_TRUE(summary) << summary.error();
    return run_dir / kLastCheckpointName;
  }();
  return ckpt;
}

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class Overfit : public ::testing::TestWithParam<Case> {};

TEST_P(Overfit, LearnsAHandfulOfScenes) {
  const auto& c = GetParam();
  auto set = common_settings();
  set.insert(set.end(), c.set.begin(), c.set.end());
  auto config = load_train_config("", set);
  ASSERT_TRUE(config) << config.error();
  if (c.warm) {
    config->init.checkpoint = marginal_checkpoint().string();
    config->init.partial = true;
  }
  const auto run_dir = jp::testing::make_temp_dir(std::string("jp-overfit-") + c.name);
  auto trainer = Trainer::create(*config, {cache(), cache()}, run_dir, false);
  ASSERT_TRUE(trainer) << trainer.error();
  auto summary = (*trainer)->run();
  ASSERT_TRUE(summary) << summary.error();
  const auto& first = summary->history.front();
  const auto& last = summary->history.back();
  ASSERT_TRUE(last.validated);
  std::printf("%s: %zu epochs, %.1f s\n", c.name, summary->history.size(), [&] {
    double t = 0;
    for (const auto& r : summary->history) t += r.train_seconds;
    return t;
  }());
  const double cv = constant_velocity_fde();
  std::printf("%s: loss %.3f -> %.3f (reg %.3f -> %.3f), focal minFDE6 %.3f m, constant velocity "
              "%.3f m\n", c.name, first.train_loss, last.train_loss, first.train_reg,
              last.train_reg, last.val.minfde_k, cv);
  EXPECT_LT(last.train_reg, first.train_reg / c.reg_factor) << c.name;
  if (c.fde_ratio > 0) {
    EXPECT_LT(last.val.minfde_k, c.fde_ratio * cv) << c.name;
  }
}

// The CVAE at 2e-3: at 3e-3 it learnt on both builds until the training Linear layers moved to the
// packed kernels (a change of rounding only), then snapped back twice and collapsed onto the
// plateau (loss 18.80 at epoch 150, Debian's build); at 2e-3 it learns steadily (20.97 -> 0.99).
// The Anchor Point Transformer at 2e-3 for 200 epochs: at 3e-3 (150 epochs) it sat on a plateau
// (loss ~18.8) that Debian's LibTorch 1.13 left after about ten epochs and the PyPI wheel's 2.16
// not at all, the two builds' rounding deciding (docs/builds.md). At 2e-3 both builds learn at
// the same pace (after 150 epochs 8.57 and 8.41; after 200: 4.9 and 5.6 at seed 3, 5.3 and 6.5 at
// seed 4).
INSTANTIATE_TEST_SUITE_P(
    PaperModels, Overfit,
    ::testing::Values(
        Case{"marginal", kMarginal, 5.0, 0.7},
        Case{"joint_loss", {"loss.kind=scene", "run.epochs=120", "optim.lr=5e-3", "optim.decay_epoch=100", "optim.lr_decayed=1e-3", "optim.grad_clip_norm=1.0"}, 3.0, 0},
        Case{"multi_mlp", {"loss.kind=scene", "model.decoder=multi_mlp", "run.epochs=150", "optim.lr=3e-3", "optim.decay_epoch=130", "optim.lr_decayed=1e-3", "optim.grad_clip_norm=1.0"}, 3.0, 0},
        Case{"anchor", {"loss.kind=scene", "model.decoder=anchor", "run.epochs=200", "optim.lr=2e-3", "optim.decay_epoch=180", "optim.lr_decayed=1e-3", "optim.grad_clip_norm=1.0"}, 2.5, 0},
        Case{"cvae", {"model.kind=cvae", "loss.kind=elbo", "loss.beta=0.05", "run.epochs=150", "optim.lr=2e-3", "optim.decay_epoch=130", "optim.lr_decayed=1e-3", "optim.grad_clip_norm=1.0"}, 3.0, 0, true}),
    [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace jp::train
