// The trainer on a small synthetic cache with a tiny SIMPL: learning, determinism, exact resume
// after an interruption, run-folder rules, a non-finite loss stopping the run, config handling.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "jp/data/scene_cache.h"
#include "jp/scene/simpl_scene.h"
#include "jp/synth/generator.h"
#include "jp/serialize/checkpoint.h"
#include "jp/train/lr_schedule.h"
#include "jp/train/trainer.h"
#include "support/shared_dir.h"

namespace jp::train {
namespace {

using serialize::load_checkpoint;

// A cache of `count` synthetic scenes (generator indices start..start+count).
std::filesystem::path make_cache(const std::filesystem::path& dir, int64_t start, int64_t count) {
  synth::GeneratorConfig generator_config;
  generator_config.seed = 7;
  const synth::ScenarioGenerator generator(generator_config);
  scene::SceneOptions options;
  auto writer = data::CacheWriter::create(dir, options, count, 4);
  EXPECT_TRUE(writer) << writer.error();
  for (int64_t i = 0; i < count; ++i) {
    const auto generated = generator.generate(start + i);
    auto built = scene::build_simpl_scene(generated.scenario, generated.map, options);
    EXPECT_TRUE(built) << built.error();
    EXPECT_TRUE((*writer)->add(i, data::encode_cache_record(*built)));
  }
  EXPECT_TRUE((*writer)->finish());
  return dir;
}

const std::filesystem::path& shared_caches() {
  static const std::filesystem::path root = [] {
    auto dir = jp::testing::make_temp_dir("jp-trainer-cache");
    make_cache(dir / "train", 0, 8);
    make_cache(dir / "val", 100, 4);
    return dir;
  }();
  return root;
}

TrainConfig tiny_config() {
  auto config = load_train_config(
      "", {"model.d_embed=16", "model.n_scene_layer=1", "model.n_scene_head=2",
           "model.num_modes=3", "run.epochs=3", "run.batch_size=4", "run.val_batch_size=4",
           "run.threads=1", "optim.lr=3e-3", "run.seed=5"});
  EXPECT_TRUE(config) << config.error();
  return *config;
}

Trainer::Data data() {
  return {shared_caches() / "train", shared_caches() / "val"};
}

std::vector<torch::Tensor> params(Trainer& trainer) {
  std::vector<torch::Tensor> out;
  for (const auto& p : trainer.model().parameters()) out.push_back(p.detach().clone());
  return out;
}

TEST(Trainer, LearnsDeterministicallyAndWritesTheRunFolder) {
  const auto run_a = jp::testing::make_temp_dir("jp-run-a");
  const auto run_b = jp::testing::make_temp_dir("jp-run-b");
  auto config = tiny_config();
  config.run.epochs = 6;
  auto a = Trainer::create(config, data(), run_a, false);
  ASSERT_TRUE(a) << a.error();
  auto sa = (*a)->run();
  ASSERT_TRUE(sa) << sa.error();
  ASSERT_EQ(sa->history.size(), 6u);
  EXPECT_LT(sa->history.back().train_loss, sa->history.front().train_loss);
  for (const auto& r : sa->history) {
    EXPECT_TRUE(r.validated);
    EXPECT_EQ(r.val.num_scenes, 4);
    EXPECT_EQ(r.train_scenes, 8);  // drop_last with 8 scenes, batch 4
  }
  ASSERT_TRUE(sa->best_epoch.has_value());
  for (const char* name : {kLastCheckpointName, kBestCheckpointName, kMetricsCsvName,
                           kMetricsJsonlName, kConfigName}) {
    EXPECT_TRUE(std::filesystem::exists(run_a / name)) << name;
  }
  auto records = read_metrics(run_a);
  ASSERT_TRUE(records);
  EXPECT_EQ(records->size(), 6u);
  auto ckpt = load_checkpoint(run_a / kLastCheckpointName);
  ASSERT_TRUE(ckpt) << ckpt.error();
  EXPECT_EQ(ckpt->epoch, 6);
  EXPECT_NE(ckpt->config_text.find("d_embed: 16"), std::string::npos);

  auto b = Trainer::create(config, data(), run_b, false);
  ASSERT_TRUE(b);
  auto sb = (*b)->run();
  ASSERT_TRUE(sb);
  for (size_t e = 0; e < 6; ++e) {
    EXPECT_EQ(sa->history[e].train_loss, sb->history[e].train_loss) << e;
    EXPECT_EQ(sa->history[e].val.brier_fde_k, sb->history[e].val.brier_fde_k) << e;
  }
  const auto pa = params(**a), pb = params(**b);
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i])) << i;
}

// The loader's workers change where batches are collated, never what is trained: 0, 1 and 3
// workers (with flip augmentation, so that the coins are exercised) give bit-identical runs.
TEST(Trainer, LoaderWorkersDoNotChangeTheRun) {
  std::vector<TrainSummary> summaries;
  std::vector<std::vector<torch::Tensor>> weights;
  for (const int workers : {0, 1, 3}) {
    auto config = tiny_config();
    config.run.epochs = 2;
    config.run.workers = workers;
    config.data.augment = true;
    config.data.flip_probability = 0.5;
    const auto dir = jp::testing::make_temp_dir("jp-run-workers");
    auto trainer = Trainer::create(config, data(), dir, false);
    ASSERT_TRUE(trainer) << trainer.error();
    auto summary = (*trainer)->run();
    ASSERT_TRUE(summary) << summary.error();
    summaries.push_back(*summary);
    weights.push_back(params(**trainer));
  }
  for (size_t w = 1; w < summaries.size(); ++w) {
    for (size_t e = 0; e < 2; ++e) {
      EXPECT_EQ(summaries[w].history[e].train_loss, summaries[0].history[e].train_loss) << w;
      EXPECT_EQ(summaries[w].history[e].val.minfde_k, summaries[0].history[e].val.minfde_k) << w;
    }
    for (size_t i = 0; i < weights[0].size(); ++i) {
      EXPECT_TRUE(torch::equal(weights[w][i], weights[0][i])) << w << " " << i;
    }
  }
}

TEST(Trainer, ResumeContinuesExactlyLikeTheUninterruptedRun) {
  const auto full_dir = jp::testing::make_temp_dir("jp-run-full");
  const auto cut_dir = jp::testing::make_temp_dir("jp-run-cut");
  const auto config = tiny_config();
  auto full = Trainer::create(config, data(), full_dir, false);
  ASSERT_TRUE(full);
  auto full_summary = (*full)->run();
  ASSERT_TRUE(full_summary);

  {  // interrupted after one epoch: the process state is gone, only the run folder remains
    auto first = Trainer::create(config, data(), cut_dir, false);
    ASSERT_TRUE(first);
    ASSERT_TRUE((*first)->run(1));
  }
  auto resumed = Trainer::create(config, data(), cut_dir, true);
  ASSERT_TRUE(resumed) << resumed.error();
  auto resumed_summary = (*resumed)->run();
  ASSERT_TRUE(resumed_summary) << resumed_summary.error();
  EXPECT_EQ(resumed_summary->first_epoch, 1);
  ASSERT_EQ(resumed_summary->history.size(), full_summary->history.size());
  for (size_t e = 0; e < full_summary->history.size(); ++e) {
    EXPECT_EQ(resumed_summary->history[e].train_loss, full_summary->history[e].train_loss) << e;
    EXPECT_EQ(resumed_summary->history[e].val_loss, full_summary->history[e].val_loss) << e;
  }
  const auto pf = params(**full), pr = params(**resumed);
  for (size_t i = 0; i < pf.size(); ++i) EXPECT_TRUE(torch::equal(pf[i], pr[i])) << i;
}

TEST(Trainer, RunFolderRules) {
  const auto dir = jp::testing::make_temp_dir("jp-run-rules");
  auto config = tiny_config();
  config.run.epochs = 1;
  auto missing = Trainer::create(config, data(), dir, true);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("nothing to resume"), std::string::npos) << missing.error();
  auto first = Trainer::create(config, data(), dir, false);
  ASSERT_TRUE(first);
  ASSERT_TRUE((*first)->run());
  auto again = Trainer::create(config, data(), dir, false);
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().find("--resume"), std::string::npos) << again.error();
  auto no_data = Trainer::create(config, {dir / "nope", {}}, jp::testing::make_temp_dir("x"), false);
  ASSERT_FALSE(no_data);
  EXPECT_NE(no_data.error().find("training data"), std::string::npos) << no_data.error();
}

TEST(Trainer, NonFiniteLossStopsAndKeepsTheLastGoodCheckpoint) {
  const auto dir = jp::testing::make_temp_dir("jp-run-nan");
  auto config = tiny_config();
  // A sane first epoch, then a learning rate that blows the weights up.
  config.optim.decay_epoch = 1;
  config.optim.lr_decayed = 1e30;
  auto trainer = Trainer::create(config, data(), dir, false);
  ASSERT_TRUE(trainer);
  auto summary = (*trainer)->run();
  ASSERT_FALSE(summary);
  EXPECT_NE(summary.error().find("non-finite loss"), std::string::npos) << summary.error();
  auto ckpt = load_checkpoint(dir / kLastCheckpointName);
  ASSERT_TRUE(ckpt) << ckpt.error();
  EXPECT_EQ(ckpt->epoch, 1);
  for (const auto& [name, tensor] : ckpt->model) {
    EXPECT_TRUE(torch::isfinite(tensor).all().item<bool>()) << name;
  }
}

TEST(TrainConfig, FilesOverridesAndErrors) {
  const auto dir = jp::testing::make_temp_dir("jp-config");
  const auto file = dir / "c.yaml";
  {
    std::ofstream out(file);
    out << "model:\n  d_embed: 32\n  dropout: 0.2\noptim.schedule: polyline\nrun: {epochs: 7}\n";
  }
  auto config = load_train_config(file.string(), {"run.batch_size=2"});
  ASSERT_TRUE(config) << config.error();
  EXPECT_EQ(config->model.d_embed, 32);
  EXPECT_DOUBLE_EQ(config->model.dropout, 0.2);
  EXPECT_EQ(config->optim.schedule, ScheduleKind::kPolyline);
  EXPECT_EQ(config->run.epochs, 7);
  EXPECT_EQ(config->run.batch_size, 2);
  // The dump reads back to the same configuration.
  auto again = load_train_config_text(dump_train_config(*config), "dump", {});
  ASSERT_TRUE(again) << again.error();
  EXPECT_EQ(dump_train_config(*again), dump_train_config(*config));

  auto unknown = load_train_config("", {"model.d_embd=3"});
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().find("model.d_embd"), std::string::npos);
  auto bad_value = load_train_config("", {"run.epochs=many"});
  ASSERT_FALSE(bad_value);
  EXPECT_NE(bad_value.error().find("run.epochs"), std::string::npos);
  auto bad_choice = load_train_config("", {"optim.schedule=cosine"});
  ASSERT_FALSE(bad_choice);
  EXPECT_NE(bad_choice.error().find("step, polyline"), std::string::npos) << bad_choice.error();
  auto invalid = load_train_config("", {"run.batch_size=0"});
  ASSERT_FALSE(invalid);
  EXPECT_NE(invalid.error().find("run.batch_size"), std::string::npos);
  auto no_steps = load_train_config("", {"run.accumulate=0"});
  ASSERT_FALSE(no_steps);
  EXPECT_NE(no_steps.error().find("run.accumulate"), std::string::npos);
  {
    std::ofstream out(dir / "broken.yaml");
    out << "model: [unclosed\n";
  }
  auto broken = load_train_config((dir / "broken.yaml").string(), {});
  ASSERT_FALSE(broken);
  EXPECT_NE(broken.error().find("broken.yaml"), std::string::npos) << broken.error();
}

TEST(TrainConfig, EveryShippedConfigLoads) {
  int count = 0;
  for (const auto& entry :
       std::filesystem::recursive_directory_iterator(jp::testing::source_dir() / "configs")) {
    if (entry.path().extension() != ".yaml") continue;
    auto config = load_train_config(entry.path().string(), {});
    EXPECT_TRUE(config) << config.error();
    ++count;
  }
  EXPECT_GE(count, 2);
}

TEST(LrSchedule, PaperStepAndReferencePolyline) {
  OptimConfig step;
  const LrSchedule paper(step);
  EXPECT_DOUBLE_EQ(paper.lr(0), 1e-3);
  EXPECT_DOUBLE_EQ(paper.lr(39), 1e-3);
  EXPECT_DOUBLE_EQ(paper.lr(40), 1e-4);
  OptimConfig poly;
  poly.schedule = ScheduleKind::kPolyline;
  const LrSchedule reference(poly);
  // simpl-spec.md §5: epochs 0..4, 36..39, 40+.
  const double expected[] = {1.0e-4, 2.8e-4, 4.6e-4, 6.4e-4, 8.2e-4};
  for (int e = 0; e < 5; ++e) EXPECT_NEAR(reference.lr(e), expected[e], 1e-12) << e;
  for (int e = 5; e <= 35; ++e) EXPECT_NEAR(reference.lr(e), 1e-3, 1e-12) << e;
  EXPECT_NEAR(reference.lr(36), 8.2e-4, 1e-12);
  EXPECT_NEAR(reference.lr(39), 2.8e-4, 1e-12);
  EXPECT_NEAR(reference.lr(40), 1e-4, 1e-12);
  EXPECT_NEAR(reference.lr(49), 1e-4, 1e-12);
}

TEST(Trainer, EpochPermutationIsAPermutationAndSeeded) {
  const auto a = epoch_permutation(100, 1, 0);
  auto sorted = a;
  std::sort(sorted.begin(), sorted.end());
  for (int64_t i = 0; i < 100; ++i) EXPECT_EQ(sorted[static_cast<size_t>(i)], i);
  EXPECT_EQ(a, epoch_permutation(100, 1, 0));
  EXPECT_NE(a, epoch_permutation(100, 1, 1));
  EXPECT_NE(a, epoch_permutation(100, 2, 0));
}

}  // namespace
}  // namespace jp::train
