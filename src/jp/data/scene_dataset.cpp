#include "jp/data/scene_dataset.h"

#include <cstdio>
#include <nlohmann/json.hpp>

#include "jp/core/file_util.h"

namespace jp::data {

namespace {

std::string hex(uint64_t value) {
  char buffer[24];
  std::snprintf(buffer, sizeof(buffer), "0x%016llx", static_cast<unsigned long long>(value));
  return buffer;
}

}  // namespace

Expected<SceneDataset> SceneDataset::open(const std::filesystem::path& dir,
                                          SceneDatasetOptions options) {
  const auto manifest_path = dir / kCacheManifestName;
  std::error_code ec;
  if (!std::filesystem::exists(manifest_path, ec)) {
    return Error{manifest_path.string() +
                 ": missing (not a scene cache, or its preprocessing did not finish)"};
  }
  JP_ASSIGN_OR_RETURN(std::string text, read_file_text(manifest_path, uint64_t{1} << 30));
  SceneDataset dataset;
  dataset.dir_ = dir;
  dataset.options_ = std::move(options);
  std::vector<std::pair<std::string, int64_t>> shard_files;
  uint64_t manifest_hash = 0;
  try {
    const nlohmann::json manifest = nlohmann::json::parse(text);
    if (manifest.value("format", std::string()) != "jointpred-scene-cache") {
      return Error{manifest_path.string() + ": not a jointpred scene cache manifest"};
    }
    const uint32_t version = manifest.at("format_version").get<uint32_t>();
    if (version != kCacheFormatVersion) {
      return Error{manifest_path.string() + ": cache format version " + std::to_string(version) +
                   ", this build reads version " + std::to_string(kCacheFormatVersion) +
                   " (stale cache: re-run `jointpred preprocess`)"};
    }
    manifest_hash = std::stoull(manifest.at("options_hash").get<std::string>(), nullptr, 16);
    dataset.options_text_ = manifest.at("scene_options").get<std::string>();
    for (const auto& shard : manifest.at("shards")) {
      shard_files.push_back(
          {shard.at("file").get<std::string>(), shard.at("num_records").get<int64_t>()});
    }
    for (const auto& entry : manifest.at("skipped")) {
      dataset.skipped_.push_back(
          {entry.at("scenario_id").get<std::string>(), entry.at("reason").get<std::string>()});
    }
  } catch (const std::exception& e) {
    return Error{manifest_path.string() + ": invalid manifest (" + e.what() + ")"};
  }
  std::optional<uint64_t> expected_hash;
  if (dataset.options_.expected_scene_options) {
    expected_hash = cache_options_hash(*dataset.options_.expected_scene_options);
    if (manifest_hash != *expected_hash) {
      return Error{manifest_path.string() + ": written with scene options hash " +
                   hex(manifest_hash) + " (" + dataset.options_text_ + "), expected " +
                   hex(*expected_hash) + " (" +
                   dataset.options_.expected_scene_options->to_string() +
                   "): stale cache, re-run `jointpred preprocess` with these options"};
    }
  } else {
    expected_hash = manifest_hash;
  }
  for (const auto& [file, num_records] : shard_files) {
    JP_ASSIGN_OR_RETURN(CacheShard shard, CacheShard::open(dir / file, expected_hash));
    if (shard.num_records() != num_records) {
      return Error{(dir / file).string() + ": holds " + std::to_string(shard.num_records()) +
                   " records, the manifest says " + std::to_string(num_records)};
    }
    const int32_t shard_index = static_cast<int32_t>(dataset.shards_.size());
    for (int64_t r = 0; r < num_records; ++r) {
      dataset.records_.push_back({shard_index, static_cast<int32_t>(r)});
    }
    dataset.shards_.push_back(std::move(shard));
  }
  return dataset;
}

bool SceneDataset::is_flipped(int64_t index) const {
  return options_.augment && flip_decision(options_.seed, epoch_, static_cast<uint64_t>(index),
                                           options_.flip.probability);
}

Expected<SceneTensors> SceneDataset::get(int64_t index) const {
  JP_CHECK(index >= 0 && index < size(), "SceneDataset::get: index ", index, " out of range [0, ",
           size(), ")");
  const auto [shard, record] = records_[index];
  JP_ASSIGN_OR_RETURN(SceneTensors scene, shards_[shard].record(record));
  if (is_flipped(index)) return flip_vertical(scene, options_.flip);
  return scene;
}

bool SceneDataset::has_future_steps(int64_t index) const {
  JP_CHECK(index >= 0 && index < size(), "SceneDataset::has_future_steps: index ", index,
           " out of range [0, ", size(), ")");
  const auto [shard, record] = records_[index];
  return shards_[shard].future_valid(record) > 0;
}

Expected<std::vector<SceneTensors>> SceneDataset::get_many(std::span<const int64_t> indices) const {
  std::vector<SceneTensors> scenes;
  scenes.reserve(indices.size());
  for (const int64_t index : indices) {
    JP_ASSIGN_OR_RETURN(SceneTensors scene, get(index));
    scenes.push_back(std::move(scene));
  }
  return scenes;
}

Expected<SceneBatch> SceneDataset::collate(std::span<const int64_t> indices) const {
  JP_ASSIGN_OR_RETURN(std::vector<SceneTensors> scenes, get_many(indices));
  return collate_inputs(scenes);
}

Expected<SceneTargets> SceneDataset::collate_targets(std::span<const int64_t> indices) const {
  JP_ASSIGN_OR_RETURN(std::vector<SceneTensors> scenes, get_many(indices));
  return data::collate_targets(scenes);
}

Expected<CollatedBatch> SceneDataset::collate_with_targets(std::span<const int64_t> indices,
                                                           const CollateOptions& options) const {
  JP_ASSIGN_OR_RETURN(std::vector<SceneTensors> scenes, get_many(indices));
  return data::collate(scenes, options);
}

}  // namespace jp::data
