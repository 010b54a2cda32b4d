// Preprocessing a discovered AV2 data set with worker threads: each worker loads and builds whole
// scenarios (SIMPL scenes) and hands them to a sink; broken scenarios are skipped with the
// reason; an output failure (disk full, permissions) is fatal. build_scene_cache writes the
// scene cache (scene_cache.h) this way: `jointpred preprocess --out`, `train` given raw AV2 data,
// and `demo`; `preprocess --export-pt` uses the same loop with its own sink.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/core/status.h"
#include "jp/scene/scene_options.h"
#include "jp/scene/simpl_scene.h"

namespace jp::data {

struct CacheBuildOptions {
  scene::SceneOptions scene;  // preprocessing options (part of the cache key)
  int threads = 0;            // worker threads; 0: all cores
  int scenes_per_shard = 256;
  bool show_progress = true;
};

struct CacheBuildSummary {
  int64_t scenes = 0;   // written
  int64_t actors = 0;   // over written scenes
  int64_t lane_tokens = 0;
  struct Skip {
    std::string what;    // scenario id or folder
    std::string reason;  // one line
  };
  std::vector<Skip> skipped;  // discovery skips and scenarios that failed to load or build
  double seconds = 0;
};

// What a sink makes of one built scene: nothing (done), a skip of this scenario with a reason
// (e.g. a model that rejects it), or a fatal error that stops the run.
struct SinkResult {
  std::string skip_reason;  // non-empty: skip the scenario
  Status fatal;             // error: stop everything
};
// Called from worker threads, once per scenario in any order; `sequence` = discovery order.
using SceneSink = std::function<SinkResult(int64_t sequence, const av2::ScenarioFiles& files,
                                           const scene::SimplScene& scene)>;
// Told about every skipped scenario (after the skip is logged); a failure is fatal.
using SkipSink = std::function<Status(int64_t sequence, const av2::ScenarioFiles& files,
                                      const std::string& reason)>;

// The worker loop; `threads` 0: all cores (never more than there are scenarios).
Expected<CacheBuildSummary> preprocess_scenes(const av2::DatasetIndex& index,
                                              const CacheBuildOptions& options,
                                              const SceneSink& on_scene,
                                              const SkipSink& on_skip = {});
// The worker count preprocess_scenes uses for `total` scenarios.
int preprocess_threads(const CacheBuildOptions& options, int64_t total);

Expected<CacheBuildSummary> build_scene_cache(const av2::DatasetIndex& index,
                                              const std::filesystem::path& out_dir,
                                              const CacheBuildOptions& options);

// True when `dir` holds a complete cache (its manifest exists).
bool is_scene_cache(const std::filesystem::path& dir);

// The scene cache of `source`: `source` itself when it is a scene cache, else the AV2 folder
// `source` preprocessed once into `cache` (reused when already there).
Expected<std::filesystem::path> prepare_cache(const std::filesystem::path& source,
                                              const std::filesystem::path& cache, int threads);

// The split folders of an AV2 tree or cache root, in this order.
inline constexpr const char* kSplitNames[] = {"train", "val", "test"};
// The split folders (of kSplitNames) that `data` holds; empty when it is not a tree.
std::vector<std::string> tree_splits(const std::filesystem::path& data);

// The scene cache of split `split` of `data`: `data/split` itself when it is a cache, else the
// AV2 split `data/split` preprocessed once into `cache_root/split` (reused when already there).
// An empty path when `data` has no such split.
Expected<std::filesystem::path> prepare_split_cache(const std::filesystem::path& data,
                                                    const std::string& split,
                                                    const std::filesystem::path& cache_root,
                                                    int threads);

}  // namespace jp::data
