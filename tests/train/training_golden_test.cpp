// The trainer against the reference SIMPL's own training numbers (golden/training/, produced by
// the public SIMPL code from the golden checkpoint on the real shared scenes):
//   - the loss gradient of every parameter at the golden weights, for every SFT evaluation path
//     that training can use (reference and factorized; fused falls back to factorized under
//     autograd, checked too);
//   - `train --init <golden ckpt>` for one Adam step leaves exp_avg = 0.1 * grad in last.ckpt;
//   - 30 full-batch Adam steps on four scenes follow the reference's loss curve.
// These lock in the trainer's faithfulness through the speed work on the training step.
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <torch/version.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/core/file_util.h"
#include "jp/data/collate.h"
#include "jp/data/scene_tensors.h"
#include "jp/losses/simpl_loss.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/scene/simpl_scene.h"
#include "jp/serialize/checkpoint.h"
#include "jp/train/train_config.h"
#include "support/run_binary.h"
#include "support/shared_dir.h"

namespace jp::train {
namespace {

using serialize::load_checkpoint;
using serialize::load_reference_checkpoint;
using serialize::read_state_dict_file;
using serialize::StateDict;

namespace fs = std::filesystem;

fs::path golden() { return *jp::testing::shared_dir() / "golden"; }
fs::path golden_ckpt() { return golden() / "simpl_av2_random_seed0.ckpt"; }

fs::path scenario_dir(const std::string& prefix) {
  for (const auto& dir : jp::testing::shared_scenario_dirs()) {
    if (dir.filename().string().rfind(prefix, 0) == 0) return dir;
  }
  return {};
}

// The scene as jointpred's preprocessing builds it (val preprocessing: no augmentation).
data::SceneTensors scene_of(const fs::path& dir) {
  auto index = av2::discover_dataset(dir);
  EXPECT_TRUE(index) << index.error();
  auto loaded = av2::load_scenario(index->scenarios.front());
  EXPECT_TRUE(loaded) << loaded.error();
  auto built = scene::build_simpl_scene(loaded->scenario, loaded->map);
  EXPECT_TRUE(built) << built.error();
  return data::to_scene_tensors(*built);
}

// A tree <root>/train/<id> holding copies (symlinks) of the shared scenario folders, so that
// `train` sees them as its training split.
fs::path tree_of(const std::vector<std::string>& prefixes, const std::string& name) {
  const fs::path root = jp::testing::make_temp_dir("jp-train-golden") / name;
  fs::create_directories(root / "train");
  for (const auto& prefix : prefixes) {
    const fs::path dir = scenario_dir(prefix);
    fs::create_directory_symlink(dir, root / "train" / dir.filename());
  }
  return root;
}

// relative error over all parameters: ||g - g_ref|| / ||g_ref||
double relative_error(const std::map<std::string, torch::Tensor>& ours, const StateDict& reference,
                      int64_t* compared) {
  double diff = 0, norm = 0;
  *compared = 0;
  for (const auto& [key, ref] : reference) {
    if (key.rfind("grad.", 0) != 0) continue;
    const std::string name = key.substr(5);
    const auto found = ours.find(name);
    EXPECT_NE(found, ours.end()) << name;
    if (found == ours.end()) continue;
    const auto r = ref.to(torch::kFloat64);
    diff += (found->second.to(torch::kFloat64) - r).pow(2).sum().item<double>();
    norm += r.pow(2).sum().item<double>();
    ++*compared;
  }
  return std::sqrt(diff / norm);
}

TEST(TrainingGolden, LossGradientAtTheGoldenWeightsEqualsTheReferenceOnEveryTrainingPath) {
  JP_REQUIRE_SHARED();
  for (const char* id : {"194e339a", "08a8b0c9"}) {
    const fs::path dir = scenario_dir(id);
    ASSERT_FALSE(dir.empty()) << id;
    auto reference =
        read_state_dict_file(golden() / "training" / (dir.filename().string() + ".pt"));
    ASSERT_TRUE(reference) << reference.error();
    double ref_loss = 0;
    for (const auto& [key, t] : *reference) {
      if (key == "loss") ref_loss = t.item<double>();
    }
    const data::SceneTensors scene = scene_of(dir);
    const auto batch = data::collate(std::span(&scene, 1));
    for (const auto path : {models::FusionPath::kReference, models::FusionPath::kFactorized,
                            models::FusionPath::kFused}) {
      SCOPED_TRACE(std::string(id) + " " + models::to_string(path));
      models::SimplModel model(models::SimplOptions{}.fusion_path(path));
      ASSERT_TRUE(load_reference_checkpoint(golden_ckpt(), *model));
      model->eval();  // the reference's eval mode: dropout off (GroupNorm only, no batch norm)
      const auto output = model->forward(batch.inputs);
      const auto terms = losses::simpl_loss(output, batch.targets);
      EXPECT_NEAR(terms.loss.item<double>(), ref_loss, 1e-5 * std::abs(ref_loss));
      terms.loss.backward();
      std::map<std::string, torch::Tensor> grads;
      for (const auto& p : model->named_parameters()) {
        grads[p.key()] =
            p.value().grad().defined() ? p.value().grad() : torch::zeros_like(p.value());
      }
      int64_t compared = 0;
      const double error = relative_error(grads, *reference, &compared);
      EXPECT_EQ(compared, 240);
      EXPECT_LT(error, 1e-4);
      std::printf("[golden] %s %s: gradient relative error %.3g over %ld parameters\n", id,
                  models::to_string(path), error, static_cast<long>(compared));
    }
  }
}

// The settings of the golden training runs: no dropout (eval mode there), no augmentation, no
// clipping, constant lr 1e-3, Adam defaults.
const std::string kReferenceSettings =
    " --set model.dropout=0 --set data.augment=false --set optim.grad_clip_norm=0"
    " --set optim.lr=1e-3 --set optim.lr_decayed=1e-3 --set optim.decay_epoch=1000"
    " --set optim.weight_decay=0 --set run.threads=1 --no-val";

// `train --init <golden ckpt>` of the paper's SIMPL with the reference settings on `tree`.
jp::testing::RunResult train_from_golden(const fs::path& tree, const fs::path& run,
                                         const std::string& extra) {
  return jp::testing::run_binary(
      JP_BINARY, "--log-level warn train --config " +
                     (jp::testing::source_dir() / "configs" / "simpl.yaml").string() + " --init " +
                     golden_ckpt().string() + " --data " + tree.string() + " --out " +
                     run.string() + kReferenceSettings + extra);
}

TEST(TrainingGolden, OneWarmStartedStepLeavesExpAvgOfATenthOfTheReferenceGradient) {
  JP_REQUIRE_SHARED();
  const fs::path tree = tree_of({"194e339a"}, "one-step");
  const fs::path run = tree.parent_path() / "run";
  const auto r = train_from_golden(tree, run, " --set run.epochs=1 --set run.batch_size=1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto checkpoint = load_checkpoint(run / "last.ckpt");
  ASSERT_TRUE(checkpoint) << checkpoint.error();
  auto reference = read_state_dict_file(golden() / "training" /
                                        (scenario_dir("194e339a").filename().string() + ".pt"));
  ASSERT_TRUE(reference);
  std::map<std::string, torch::Tensor> exp_avg;
  ASSERT_EQ(checkpoint->optimizer.state.size(), 240u);
  for (const auto& [index, state] : checkpoint->optimizer.state) {
    exp_avg[checkpoint->model[static_cast<size_t>(index)].first] = state.exp_avg / 0.1;
  }
  int64_t compared = 0;
  const double error = relative_error(exp_avg, *reference, &compared);
  EXPECT_EQ(compared, 240);
  EXPECT_LT(error, 1e-4);
  // The warm start is recorded with its digest.
  const std::string config = jp::testing::read_text_file((run / "config.yaml").string());
  EXPECT_NE(config.find("checkpoint: \"" + golden_ckpt().string() + "\""), std::string::npos);
  EXPECT_NE(config.find("sha256: \""), std::string::npos);
}

// The training losses of a run folder's metrics.jsonl, one per epoch.
std::vector<double> train_losses(const fs::path& run) {
  std::ifstream metrics(run / "metrics.jsonl");
  std::vector<double> out;
  for (std::string line; std::getline(metrics, line);) {
    if (!line.empty()) out.push_back(nlohmann::json::parse(line)["train_loss"].get<double>());
  }
  return out;
}

// 30 full-batch steps from the golden checkpoint on the four curve scenes (one batch of four per
// epoch: no shuffling effect), with `extra` settings; the run folder is `name` beside the tree.
jp::testing::RunResult train_curve(const std::string& name, const std::string& extra,
                                   fs::path* run) {
  const fs::path tree = tree_of({"08a8b0c9", "0a0a2bb7", "194e339a", "24520ce8"}, name);
  *run = tree.parent_path() / "run";
  return train_from_golden(tree, *run, " --set run.epochs=30 --set run.batch_size=4" + extra);
}

TEST(TrainingGolden, ThirtyFullBatchStepsFollowTheReferenceLossCurve) {
  JP_REQUIRE_SHARED();
  std::vector<double> reference;
  std::ifstream curve(golden() / "training" / "reference_curve_4dev.jsonl");
  for (std::string line; std::getline(curve, line);) {
    if (!line.empty()) reference.push_back(nlohmann::json::parse(line)["loss"].get<double>());
  }
  ASSERT_EQ(reference.size(), 30u);
  fs::path run;
  const auto r = train_curve("curve", "", &run);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<double> ours = train_losses(run);
  ASSERT_EQ(ours.size(), 30u);
  double worst_first10 = 0, worst = 0;
  for (size_t i = 0; i < 30; ++i) {
    const double rel = std::abs(ours[i] - reference[i]) / std::abs(reference[i]);
    if (i < 10) worst_first10 = std::max(worst_first10, rel);
    worst = std::max(worst, rel);
  }
  std::printf(
      "[golden] loss curve: worst relative deviation %.3g (steps 1-10), %.3g (1-30); "
      "step 30: %.6f vs %.6f\n",
      worst_first10, worst, ours[29], reference[29]);
  EXPECT_LT(worst_first10, 0.01);
  EXPECT_LT(worst, 0.05);
}

// run.precision bf16 (autocast of forward and loss, fp32 weights and Adam; the trajectory heads in
// fp32): the same 30-step curve against fp32's. Within 2 %: every one of the first five steps, the
// mean over the 30 steps and the last step. Not asserted: each of the 30 steps. From step 6 on the
// curve holds a winner-takes-all mode switch (the regression loss jumps by ~3 % in fp32 and in the
// reference's curve), and bf16's rounding moves that jump by a step or changes its size: the
// worst single step measured 2.2, 1.3, 5.8 and 1.7 % at 1-4 threads, while the mean stayed at
// 0.7-1.1 % (fp32 at 2-4 threads against 1 thread: up to 1.0 %). LibTorch 1.13 builds refuse bf16
// with one line before the run folder exists.
TEST(TrainingGolden, Bf16AutocastFollowsTheFp32CurveOrIsRefusedOnLibTorch1) {
  JP_REQUIRE_SHARED();
  fs::path bf16_run;
  const auto bf16 = train_curve("curve-bf16", " --set run.precision=bf16", &bf16_run);
  if (TORCH_VERSION_MAJOR < 2) {
    EXPECT_NE(bf16.exit_code, 0);
    EXPECT_NE(bf16.err.find("run.precision: precision 'bf16' needs LibTorch >= 2"),
              std::string::npos)
        << bf16.err;
    EXPECT_FALSE(fs::exists(bf16_run));
    return;
  }
  ASSERT_EQ(bf16.exit_code, 0) << bf16.err;
  fs::path fp32_run;
  const auto fp32 = train_curve("curve-fp32", "", &fp32_run);
  ASSERT_EQ(fp32.exit_code, 0) << fp32.err;
  const std::vector<double> low = train_losses(bf16_run), full = train_losses(fp32_run);
  ASSERT_EQ(low.size(), 30u);
  ASSERT_EQ(full.size(), 30u);
  double worst = 0, worst_first5 = 0, mean = 0;
  for (size_t i = 0; i < 30; ++i) {
    const double rel = std::abs(low[i] - full[i]) / full[i];
    worst = std::max(worst, rel);
    if (i < 5) worst_first5 = std::max(worst_first5, rel);
    mean += rel / 30.0;
  }
  const double last = std::abs(low[29] - full[29]) / full[29];
  std::printf(
      "[golden] bf16 vs fp32 loss curve: relative deviation mean %.3g, steps 1-5 at most "
      "%.3g, step 30 %.3g (%.6f vs %.6f), worst single step %.3g\n",
      mean, worst_first5, last, low[29], full[29], worst);
  EXPECT_LT(worst_first5, 0.02);
  EXPECT_LT(mean, 0.02);
  EXPECT_LT(last, 0.02);
  // The run records its precision: its config.yaml reads back as bf16.
  const auto recorded = jp::train::load_train_config((bf16_run / "config.yaml").string(), {});
  ASSERT_TRUE(recorded.has_value()) << recorded.error();
  EXPECT_EQ(recorded.value().run.precision, jp::models::Precision::kBf16);
}

TEST(TrainingGolden, WarmStartsRefuseBadFilesWithOneLineAndNoRunFolder) {
  JP_REQUIRE_SHARED();
  const fs::path tree = tree_of({"194e339a"}, "bad-init");
  const fs::path dir = tree.parent_path();
  const std::string config = (jp::testing::source_dir() / "configs" / "simpl.yaml").string();
  {
    std::ofstream garbage(dir / "garbage.ckpt");
    garbage << "not a checkpoint";
  }
  const auto bytes = jp::read_file_bytes(golden_ckpt()).value();
  {
    std::ofstream truncated(dir / "truncated.ckpt", std::ios::binary);
    truncated.write(reinterpret_cast<const char*>(bytes.data()),
                    static_cast<std::streamsize>(bytes.size() / 2));
  }
  struct Case {
    std::string args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"--init " + (dir / "missing.ckpt").string(), "missing.ckpt"},
      {"--init " + (dir / "garbage.ckpt").string(), "garbage.ckpt: neither a jointpred checkpoint"},
      {"--init " + (dir / "truncated.ckpt").string(), "truncated.ckpt"},
      {"--init " + golden_ckpt().string() + " --set model.d_embed=64", "add --init-partial"},
      {"--init " + golden_ckpt().string() + " --resume", "--init starts a new run"},
      {"--init-partial", "--init-partial needs --init"},
  };
  for (const auto& c : cases) {
    const fs::path run = dir / "run";
    const auto r = jp::testing::run_binary(JP_BINARY, "--log-level warn train --config " + config +
                                                          " --data " + tree.string() + " --out " +
                                                          run.string() + " --no-val " + c.args);
    EXPECT_EQ(r.exit_code, 1) << c.args;
    EXPECT_EQ(jp::testing::count_lines(r.err), 1) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << ": " << r.err;
    EXPECT_FALSE(fs::exists(run)) << c.args;
  }
  // Another architecture from the golden SIMPL: the encoder loads, the new decoder is reported.
  const fs::path run = dir / "partial";
  const auto r = jp::testing::run_binary(
      JP_BINARY, "--log-level warn train --config " +
                     (jp::testing::source_dir() / "configs" / "paper" / "multi_mlp.yaml").string() +
                     " --init " + golden_ckpt().string() + " --init-partial --data " +
                     tree.string() + " --out " + run.string() +
                     " --no-val --set run.epochs=1 --set run.batch_size=1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("--init-partial: loaded "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" new ("), std::string::npos) << r.out;
}

}  // namespace
}  // namespace jp::train
