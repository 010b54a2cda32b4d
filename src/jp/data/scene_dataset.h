// An indexable dataset over a preprocessing cache (scene_cache.h): size(), get(i) -> scene
// tensors, collate(indices) -> SceneBatch (+ SceneTargets for the loss). Opening maps every
// shard once; get(i) decompresses one record. Every const member is safe to call from several
// threads at once (batch_loader.h does); set_epoch is not.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "jp/core/status.h"
#include "jp/data/collate.h"
#include "jp/data/flip_augmentation.h"
#include "jp/data/scene_cache.h"
#include "jp/scene/scene_options.h"

namespace jp::data {

struct SceneDatasetOptions {
  // The scene options the cache must have been written with (stale caches are rejected);
  // nullopt accepts whatever the manifest says.
  std::optional<scene::SceneOptions> expected_scene_options = scene::SceneOptions{};
  bool augment = false;  // training: vertical flip with flip.probability (§1.9)
  FlipOptions flip;
  uint64_t seed = 0;  // augmentation coin = f(seed, epoch, index)
};

class SceneDataset {
 public:
  // Reads <dir>/manifest.json and maps every shard. Errors: no manifest (incomplete or no
  // cache), another format version or options hash (stale cache), a truncated or corrupt shard
  // (naming the file).
  static Expected<SceneDataset> open(const std::filesystem::path& dir,
                                     SceneDatasetOptions options = {});

  int64_t size() const { return static_cast<int64_t>(records_.size()); }
  // Scene `index` in cache order (fresh tensors; flipped when augmenting). Errors name the shard
  // and record.
  Expected<SceneTensors> get(int64_t index) const;
  // True when scene `index` has at least one future step (test-split scenes have none); reads
  // the record's header only.
  bool has_future_steps(int64_t index) const;
  Expected<SceneBatch> collate(std::span<const int64_t> indices) const;
  Expected<SceneTargets> collate_targets(std::span<const int64_t> indices) const;
  Expected<CollatedBatch> collate_with_targets(std::span<const int64_t> indices,
                                               const CollateOptions& options = {}) const;

  // Selects the augmentation coins of an epoch (the flip decision is f(seed, epoch, index)).
  void set_epoch(uint64_t epoch) { epoch_ = epoch; }
  bool is_flipped(int64_t index) const;
  const std::vector<CacheWriter::Skipped>& skipped() const { return skipped_; }
  const std::string& scene_options_text() const { return options_text_; }

 private:
  Expected<std::vector<SceneTensors>> get_many(std::span<const int64_t> indices) const;

  std::filesystem::path dir_;
  SceneDatasetOptions options_;
  std::vector<CacheShard> shards_;
  std::vector<std::pair<int32_t, int32_t>> records_;  // (shard, record in shard)
  std::vector<CacheWriter::Skipped> skipped_;
  std::string options_text_;
  uint64_t epoch_ = 0;
};

}  // namespace jp::data
