// `jointpred preprocess --data DIR --out CACHE [--threads N]`: the SIMPL preprocessing of a whole
// AV2 tree into the scene cache (data/scene_cache.h), in parallel (each worker thread does whole
// scenarios), with a progress bar and a summary; broken scenarios are skipped with the reason.
// `jointpred preprocess --data DIR --export-pt OUT_DIR [--checkpoint CKPT]`: one <id>.pt (golden
// key layout, torch zip format) and <id>.json per scenario instead; with a checkpoint (SIMPL
// reference .ckpt, plain {name: tensor} .pt, or our own training checkpoint) also the eval-mode
// model outputs out_cls, out_reg, out_vel, out_param (golden/README.md, stage 4).
// --threads N is the worker count and, together, torch's intra-op and OpenBLAS's thread count
// (jp::models::set_num_threads); the model forward is serialised across workers so the two
// pools never multiply (design.md §4).
#include <c10/core/InferenceMode.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/cli/command.h"
#include "jp/core/log.h"
#include "jp/core/progress.h"
#include "jp/data/collate.h"
#include "jp/data/cache_builder.h"
#include "jp/data/pt_export.h"
#include "jp/data/scene_cache.h"
#include "jp/data/scene_tensors.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/models/threads.h"
#include "jp/scene/simpl_scene.h"
#include "jp/train/checkpoint.h"

namespace jp::cli {

namespace {

struct PreprocessOptions {
  std::string data;             // AV2 tree, split folder or scenario folder
  std::string out;              // cache folder (exclusive with export_pt)
  std::string export_pt;        // folder for <id>.pt / <id>.json
  std::string checkpoint;       // with export_pt: add the model outputs of this checkpoint
  int threads = 0;              // workers and torch/OpenBLAS threads; 0: hardware concurrency
  int scenes_per_shard = 256;   // cache shard size
  bool fix_far_filter = false;  // SceneOptions::far_filter_observed_steps_only (quirk 8B.2)
  std::string degenerate_lanes = "fallback";  // DegenerateLanePolicy
  std::string future_mode = "auto";           // FutureMode
};

// The SIMPL model of a checkpoint, in eval mode, shared by the workers.
class SceneModel {
 public:
  explicit SceneModel(models::SimplModel model) : model_(std::move(model)) {}

  // out_cls [N_a, K], out_reg / out_vel [N_a, K, T, 2], out_param [N_a, K, P, 2]: the golden
  // stage-4 keys, actor frames. One forward at a time (see the file comment).
  // A scene the model rejects (a broken contract, e.g. no lane tokens) is an error, so that the
  // scenario is skipped with the reason instead of ending the run.
  Expected<std::vector<std::pair<std::string, torch::Tensor>>> outputs(
      const scene::SimplScene& scene) {
    try {
      const std::vector<data::SceneTensors> one = {data::to_scene_tensors(scene)};
      const data::SceneBatch batch = data::collate_inputs(one);
      std::lock_guard<std::mutex> lock(mutex_);
      c10::InferenceMode inference;  // thread-local: set in the calling worker
      const models::ModelOutput out = model_->forward(batch);
      return std::vector<std::pair<std::string, torch::Tensor>>{
          {"out_cls", out.probs.contiguous()},
          {"out_reg", out.trajectories.contiguous()},
          {"out_vel", out.velocities.contiguous()},
          {"out_param", out.control_points.contiguous()}};
    } catch (const c10::Error& error) {
      return Error{"model forward: " + std::string(error.what_without_backtrace())};
    } catch (const std::exception& error) {
      return Error{"model forward: " + std::string(error.what())};
    }
  }

 private:
  std::mutex mutex_;
  models::SimplModel model_;
};

std::unique_ptr<SceneModel> load_scene_model(const std::string& path) {
  auto state = train::read_state_dict_file(path);
  if (!state) throw CommandError(state.error());
  models::SimplModel model;
  if (Status status = train::load_state_dict(*model, *state, path); !status) {
    throw CommandError(status.message());
  }
  model->eval();
  return std::make_unique<SceneModel>(std::move(model));
}

int run_preprocess(const PreprocessOptions& options) {
  if (options.out.empty() == options.export_pt.empty()) {
    throw CommandError("preprocess: give exactly one of --out CACHE and --export-pt OUT_DIR");
  }
  if (!options.checkpoint.empty()) {
    if (options.export_pt.empty()) throw CommandError("preprocess: --checkpoint needs --export-pt");
  }
  scene::SceneOptions scene_options;
  scene_options.far_filter_observed_steps_only = options.fix_far_filter;
  scene_options.degenerate_lane_policy = options.degenerate_lanes == "error"
                                             ? scene::DegenerateLanePolicy::kError
                                             : scene::DegenerateLanePolicy::kFallback;
  scene_options.future_mode = options.future_mode == "with_future" ? scene::FutureMode::kWithFuture
                              : options.future_mode == "no_future" ? scene::FutureMode::kNoFuture
                                                                   : scene::FutureMode::kAuto;
  if (Status status = scene_options.validate(); !status) throw CommandError(status.message());

  std::unique_ptr<SceneModel> model;
  if (!options.checkpoint.empty()) model = load_scene_model(options.checkpoint);
  auto index = av2::discover_dataset(options.data);
  if (!index) throw CommandError(index.error());
  const int64_t total = static_cast<int64_t>(index->scenarios.size());

  data::CacheBuildOptions build;
  build.scene = scene_options;
  build.threads = options.threads;
  build.scenes_per_shard = options.scenes_per_shard;
  const int num_threads = data::preprocess_threads(build, total);
  // Workers run the model one scene at a time: torch and OpenBLAS get the same count.
  models::set_num_threads(num_threads);
  log::info("preprocess: {} scenarios from {} with {} threads ({})", total, options.data,
            num_threads, scene_options.to_string());

  Expected<data::CacheBuildSummary> summary = Error("unset");
  if (!options.out.empty()) {
    summary = data::build_scene_cache(*index, options.out, build);
  } else {
    std::error_code ec;
    std::filesystem::create_directories(options.export_pt, ec);
    if (ec) throw CommandError(options.export_pt + ": cannot create (" + ec.message() + ")");
    summary = data::preprocess_scenes(
        *index, build,
        [&](int64_t, const av2::ScenarioFiles&, const scene::SimplScene& scene) -> data::SinkResult {
          if (!model) return {{}, data::export_scene_files(scene, options.export_pt)};
          auto outputs = model->outputs(scene);
          if (!outputs) return {outputs.error(), {}};  // the model rejects this scene: a skip
          return {{}, data::export_scene_files(scene, options.export_pt, *outputs)};
        });
  }
  if (!summary) throw CommandError(summary.error());
  const int64_t ok = summary->scenes;
  std::printf(
      "preprocessed %ld of %ld scenarios in %.2f s (%.2f ms per scenario per thread, %d "
      "threads): %ld actors, %ld lane tokens -> %s\n",
      static_cast<long>(ok), static_cast<long>(total), summary->seconds,
      ok > 0 ? 1e3 * summary->seconds * num_threads / static_cast<double>(ok) : 0.0, num_threads,
      static_cast<long>(summary->actors), static_cast<long>(summary->lane_tokens),
      (options.out.empty() ? options.export_pt : options.out).c_str());
  if (!summary->skipped.empty()) {
    std::printf("skipped %zu:\n", summary->skipped.size());
    for (const auto& s : summary->skipped) std::printf("  %s: %s\n", s.what.c_str(), s.reason.c_str());
  }
  return ok > 0 || total == 0 ? 0 : 1;
}

}  // namespace

Command add_preprocess_command(CLI::App& root) {
  auto options = std::make_shared<PreprocessOptions>();
  Command command;
  command.app = root.add_subcommand(
      "preprocess", "SIMPL preprocessing of an AV2 tree into a scene cache (or .pt exports)");
  command.app->add_option("--data", options->data, "AV2 tree, split folder or scenario folder")
      ->required();
  command.app->add_option("--out", options->out, "scene cache folder to write");
  command.app->add_option("--export-pt", options->export_pt,
                          "write <id>.pt (golden tensor layout) and <id>.json per scenario here");
  command.app->add_option("--checkpoint", options->checkpoint,
                          "with --export-pt: add the eval-mode SIMPL outputs out_cls, out_reg, out_vel, "
                          "out_param of this checkpoint (.ckpt, plain .pt or ours)");
  command.app->add_option("--threads", options->threads, "worker threads, also torch intra-op and OpenBLAS threads (0: all cores)")
      ->check(CLI::Range(0, 1024));
  command.app->add_option("--shard-size", options->scenes_per_shard, "scenarios per cache shard")
      ->check(CLI::Range(1, 1 << 20));
  command.app->add_flag("--fix-far-filter", options->fix_far_filter,
                        "far-from-map test on observed steps only (fixes reference quirk 8B.2)");
  command.app
      ->add_option("--degenerate-lanes", options->degenerate_lanes,
                   "lane pieces with p10 == p0: fallback direction or error")
      ->check(CLI::IsMember({"fallback", "error"}));
  command.app
      ->add_option("--future", options->future_mode,
                   "time axis: auto (test split iff no future states), with_future, "
                   "no_future")
      ->check(CLI::IsMember({"auto", "with_future", "no_future"}));
  command.run = [options] { return run_preprocess(*options); };
  return command;
}

}  // namespace jp::cli
