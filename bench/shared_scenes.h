// The shared real AV2 scenes of the benchmarks (JP_SHARED_DIR, else ../shared beside the
// source tree): loaded, built into SIMPL scenes, and written into a scene cache in a temporary
// folder. Header-only; used by bench_scene and bench_train.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/data/scene_cache.h"
#include "jp/scene/simpl_scene.h"

namespace jp::bench {

inline std::filesystem::path shared_root() {
  if (const char* env = std::getenv("JP_SHARED_DIR")) return env;
  return std::filesystem::path(JP_SOURCE_DIR).parent_path() / "shared";
}

struct SharedScenes {
  std::vector<av2::LoadedScenario> scenarios;
  std::vector<scene::SimplScene> scenes;
  std::filesystem::path cache_dir;  // the scenes as a scene cache
  std::string error;                // non-empty: no scenes (the cause)
};

// `count` batches of `batch` indices into [0, scenes), a fixed pseudo-random draw.
inline std::vector<std::vector<int64_t>> random_batches(int64_t count, int64_t batch,
                                                        int64_t scenes, uint64_t seed) {
  std::vector<std::vector<int64_t>> out;
  for (int64_t b = 0; b < count; ++b) {
    std::vector<int64_t> indices;
    for (int64_t i = 0; i < batch; ++i) {
      seed = seed * 6364136223846793005ull + 1442695040888963407ull;
      indices.push_back(static_cast<int64_t>((seed >> 33) % static_cast<uint64_t>(scenes)));
    }
    out.push_back(std::move(indices));
  }
  return out;
}

inline SharedScenes load_shared_scenes(const std::string& cache_name) {
  SharedScenes out;
  auto index = av2::discover_dataset(shared_root() / "data" / "av2");
  if (!index) {
    out.error = index.error();
    return out;
  }
  for (const auto& files : index->scenarios) {
    auto loaded = av2::load_scenario(files);
    if (!loaded) {
      out.error = loaded.error();
      return out;
    }
    auto scene = scene::build_simpl_scene(loaded->scenario, loaded->map);
    if (!scene) {
      out.error = scene.error();
      return out;
    }
    out.scenarios.push_back(std::move(loaded).value());
    out.scenes.push_back(std::move(scene).value());
  }
  out.cache_dir = std::filesystem::temp_directory_path() /
                  (cache_name + "-" + std::to_string(::getpid()));
  auto writer = data::CacheWriter::create(out.cache_dir, scene::SceneOptions{},
                                          static_cast<int64_t>(out.scenes.size()));
  if (!writer) {
    out.error = writer.error();
    return out;
  }
  for (size_t i = 0; i < out.scenes.size(); ++i) {
    if (Status added = (*writer)->add(static_cast<int64_t>(i),
                                      data::encode_cache_record(out.scenes[i]));
        !added) {
      out.error = added.message();
      return out;
    }
  }
  if (Status status = (*writer)->finish(); !status) out.error = status.message();
  return out;
}

}  // namespace jp::bench
