// `jointpred preprocess --data DIR --out CACHE [--threads N]`: the SIMPL preprocessing of a whole
// AV2 tree into scene caches (data/scene_cache.h): a tree with train/ val/ test/ folders gives
// one cache per split under CACHE (the splits are never merged), any other folder one cache. It
// runs in parallel (each worker thread does whole scenarios), with a progress bar and a summary;
// broken scenarios are skipped with the reason.
// `jointpred preprocess --data DIR --export-pt OUT_DIR [--checkpoint CKPT]`: one <id>.pt (golden
// key layout, torch zip format) and <id>.json per scenario instead; with a checkpoint (SIMPL
// reference .ckpt, plain {name: tensor} .pt, or our own training checkpoint of any model, built
// from its stored configuration) also the eval-mode model outputs out_cls, out_reg, out_vel,
// out_param (the golden stage-4 keys; out_vel / out_param where the decoder has them).
// --threads N is the worker count (default: every core) and, when given, torch's intra-op and
// OpenBLAS's thread count too (else 1, models/threads.h); the model forward is serialised across
// workers so the two pools never multiply (architecture.md §4).
#include <c10/core/InferenceMode.h>

#include <algorithm>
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
#include "jp/core/dir_lock.h"
#include "jp/core/log.h"
#include "jp/core/progress.h"
#include "jp/data/collate.h"
#include "jp/data/cache_builder.h"
#include "jp/data/pt_export.h"
#include "jp/data/scene_cache.h"
#include "jp/data/scene_tensors.h"
#include "jp/models/threads.h"
#include "jp/scene/simpl_scene.h"
#include "jp/predict/predictor.h"

namespace jp::cli {

namespace {

struct PreprocessOptions {
  std::string data;             // AV2 tree, split folder or scenario folder
  std::string out;              // cache folder (exclusive with export_pt)
  std::string export_pt;        // folder for <id>.pt / <id>.json
  std::string checkpoint;       // with export_pt: add the model outputs of this checkpoint
  int threads = 0;              // workers (0: every core); N >= 1 also torch/OpenBLAS threads
  int scenes_per_shard = 256;   // cache shard size
  bool fix_far_filter = false;  // SceneOptions::far_filter_observed_steps_only (quirk 8B.2)
  std::string degenerate_lanes = "fallback";  // DegenerateLanePolicy
  std::string future_mode = "auto";           // FutureMode
};

// The model of a checkpoint (built from the checkpoint's own configuration: any width, decoder
// or model kind; a reference / plain state dict is the default SIMPL), in eval mode, shared by
// the workers.
class SceneModel {
 public:
  explicit SceneModel(predict::LoadedModel loaded) : loaded_(std::move(loaded)) {}

  // out_cls [N_a, K], out_reg [N_a, K, T, 2], and where the decoder has them out_vel
  // [N_a, K, T, 2] and out_param [N_a, K, P, 2]: the golden stage-4 keys, actor frames. One
  // forward at a time (see the file comment). A scene the model rejects (a broken contract,
  // e.g. no lane tokens) is an error, so that the scenario is skipped with the reason instead of
  // ending the run.
  Expected<std::vector<std::pair<std::string, torch::Tensor>>> outputs(
      const scene::SimplScene& scene) {
    try {
      const std::vector<data::SceneTensors> one = {data::to_scene_tensors(scene)};
      const data::SceneBatch batch = data::collate_inputs(one);
      std::lock_guard<std::mutex> lock(mutex_);
      c10::InferenceMode inference;  // thread-local: set in the calling worker
      const models::ModelOutput out = loaded_.model->forward(batch);
      std::vector<std::pair<std::string, torch::Tensor>> tensors = {
          {"out_cls", out.probs.contiguous()}, {"out_reg", out.trajectories.contiguous()}};
      if (out.velocities.defined()) tensors.emplace_back("out_vel", out.velocities.contiguous());
      if (out.control_points.defined()) {
        tensors.emplace_back("out_param", out.control_points.contiguous());
      }
      return tensors;
    } catch (const c10::Error& error) {
      return Error{"model forward: " + std::string(error.what_without_backtrace())};
    } catch (const std::exception& error) {
      return Error{"model forward: " + std::string(error.what())};
    }
  }

 private:
  std::mutex mutex_;
  predict::LoadedModel loaded_;
};

std::unique_ptr<SceneModel> load_scene_model(const std::string& path) {
  auto loaded = predict::load_model(path);
  if (!loaded) throw CommandError(loaded.error());
  log::info("preprocess: model outputs of {} ({})", path, loaded->description);
  return std::make_unique<SceneModel>(std::move(*loaded));
}

void print_summary(const data::CacheBuildSummary& summary, int64_t total, int num_threads,
                   const std::string& where) {
  const int64_t ok = summary.scenes;
  std::printf(
      "preprocessed %ld of %ld scenarios in %.2f s (%.2f ms per scenario per thread, %d "
      "threads): %ld actors, %ld lane tokens -> %s\n",
      static_cast<long>(ok), static_cast<long>(total), summary.seconds,
      ok > 0 ? 1e3 * summary.seconds * num_threads / static_cast<double>(ok) : 0.0, num_threads,
      static_cast<long>(summary.actors), static_cast<long>(summary.lane_tokens), where.c_str());
  if (!summary.skipped.empty()) {
    std::printf("skipped %zu:\n", summary.skipped.size());
    for (const auto& s : summary.skipped) std::printf("  %s: %s\n", s.what.c_str(), s.reason.c_str());
  }
  // The cache's size on disk, and what AV2's training split would take at this mean.
  std::error_code ec;
  uint64_t bytes = 0;
  for (const auto& entry : std::filesystem::directory_iterator(where, ec)) {
    if (entry.path().extension() == ".jps") bytes += entry.file_size(ec);
  }
  if (ok > 0 && bytes > 0) {
    constexpr double kAv2TrainScenarios = 199908;
    const double per_scene = static_cast<double>(bytes) / static_cast<double>(ok);
    std::printf("cache size %.1f MB, %.1f KB per scene; AV2's %.0f training scenarios would take "
                "about %.1f GB at this mean\n",
                static_cast<double>(bytes) / 1e6, per_scene / 1e3, kAv2TrainScenarios,
                per_scene * kAv2TrainScenarios / 1e9);
  }
}

// `--out`: an AV2 tree with split folders becomes a cache root with one cache per split
// (CACHE/train, CACHE/val, CACHE/test), which `train` and `eval` read as such; any other input
// (a split folder, scenario folders) becomes one cache at CACHE.
int write_caches(const PreprocessOptions& options, const data::CacheBuildOptions& build,
                 const av2::DatasetIndex& index, int num_threads) {
  namespace fs = std::filesystem;
  const fs::path out = options.out;
  const std::vector<std::string> splits = data::tree_splits(options.data);
  if (splits.empty()) {
    auto summary = data::build_scene_cache(index, out, build);
    if (!summary) throw CommandError(summary.error());
    print_summary(*summary, static_cast<int64_t>(index.scenarios.size()), num_threads, options.out);
    return summary->scenes > 0 || index.scenarios.empty() ? 0 : 1;
  }
  // A cache root: locked as a whole, and never a cache itself (a merged cache written there by
  // an older build would otherwise shadow the split caches).
  auto lock = DirLock::acquire(out, "scene cache root");
  if (!lock) throw CommandError(lock.error());
  std::error_code ec;
  if (data::is_scene_cache(out)) {
    log::warn("{}: removing the merged cache of an earlier preprocess (splits are kept apart "
              "now, one cache per split)", out.string());
    fs::remove(out / data::kCacheManifestName, ec);
    if (ec) throw CommandError((out / data::kCacheManifestName).string() + ": " + ec.message());
  }
  int64_t outside = 0;
  for (const auto& files : index.scenarios) {
    if (std::find(splits.begin(), splits.end(), files.split) == splits.end()) ++outside;
  }
  if (outside > 0) {
    log::warn("{}: {} scenarios lie outside the train/, val/ and test/ folders and are not "
              "cached", options.data, outside);
  }
  int64_t total_written = 0, total_scenarios = 0;
  bool empty_split = false;
  for (const auto& split : splits) {
    auto split_index = av2::discover_dataset(fs::path(options.data) / split);
    if (!split_index) {
      log::warn("{}", split_index.error());
      continue;
    }
    const int64_t split_total = static_cast<int64_t>(split_index->scenarios.size());
    auto summary = data::build_scene_cache(*split_index, out / split, build);
    if (!summary) throw CommandError(summary.error());
    std::printf("%s: ", split.c_str());
    print_summary(*summary, split_total, num_threads, (out / split).string());
    total_written += summary->scenes;
    total_scenarios += split_total;
    if (summary->scenes == 0 && split_total > 0) empty_split = true;
  }
  std::printf("cache root %s: %ld of %ld scenarios in %zu split caches (%s)%s\n", out.c_str(),
              static_cast<long>(total_written), static_cast<long>(total_scenarios), splits.size(),
              [&] {
                std::string names;
                for (const auto& s : splits) names += (names.empty() ? "" : ", ") + s;
                return names;
              }().c_str(),
              outside > 0 ? (", " + std::to_string(outside) + " outside the splits not cached").c_str()
                          : "");
  return empty_split || total_written == 0 ? 1 : 0;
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
  // Workers run the model one scene at a time. Workers are whole-scenario jobs (they never
  // spin-wait), so by default every core gets one; torch and OpenBLAS get the --threads count
  // when one is given, else the default of 1 (models/threads.h).
  models::set_num_threads(options.threads > 0 ? num_threads : models::kDefaultThreads);
  log::info("preprocess: {} scenarios from {} with {} threads ({})", total, options.data,
            num_threads, scene_options.to_string());

  if (!options.out.empty()) return write_caches(options, build, *index, num_threads);

  std::error_code ec;
  std::filesystem::create_directories(options.export_pt, ec);
  if (ec) throw CommandError(options.export_pt + ": cannot create (" + ec.message() + ")");
  auto lock = DirLock::acquire(options.export_pt, "export folder");
  if (!lock) throw CommandError(lock.error());
  auto summary = data::preprocess_scenes(
      *index, build,
      [&](int64_t, const av2::ScenarioFiles&, const scene::SimplScene& scene) -> data::SinkResult {
        if (!model) return {{}, data::export_scene_files(scene, options.export_pt)};
        auto outputs = model->outputs(scene);
        if (!outputs) return {outputs.error(), {}};  // the model rejects this scene: a skip
        return {{}, data::export_scene_files(scene, options.export_pt, *outputs)};
      });
  if (!summary) throw CommandError(summary.error());
  print_summary(*summary, total, num_threads, options.export_pt);
  return summary->scenes > 0 || total == 0 ? 0 : 1;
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
  command.app
      ->add_option("--threads", options->threads,
                   "worker threads (default and 0: every core); N >= 1 also sets torch + OpenBLAS "
                   "threads (default 1)")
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
