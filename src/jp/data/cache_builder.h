// Preprocesses a discovered AV2 data set into a scene cache (scene_cache.h) with worker threads:
// each worker loads, builds and encodes whole scenarios; broken ones are skipped with the reason
// and recorded in the manifest; an output failure (disk full, permissions) is fatal. Used by
// `jointpred preprocess --out`, by `train` when given raw AV2 data, and by `demo`.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/core/status.h"
#include "jp/scene/scene_options.h"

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

Expected<CacheBuildSummary> build_scene_cache(const av2::DatasetIndex& index,
                                              const std::filesystem::path& out_dir,
                                              const CacheBuildOptions& options);

// True when `dir` holds a complete cache (its manifest exists).
bool is_scene_cache(const std::filesystem::path& dir);

}  // namespace jp::data
