#include "jp/data/cache_builder.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <thread>

#include "jp/core/log.h"
#include "jp/core/progress.h"
#include "jp/data/scene_cache.h"

namespace jp::data {

bool is_scene_cache(const std::filesystem::path& dir) {
  std::error_code ec;
  return std::filesystem::is_regular_file(dir / kCacheManifestName, ec);
}

int preprocess_threads(const CacheBuildOptions& options, int64_t total) {
  const int64_t hardware = std::max(1u, std::thread::hardware_concurrency());
  return static_cast<int>(std::clamp<int64_t>(options.threads > 0 ? options.threads : hardware, 1,
                                              std::max<int64_t>(total, 1)));
}

Expected<CacheBuildSummary> preprocess_scenes(const av2::DatasetIndex& index,
                                              const CacheBuildOptions& options,
                                              const SceneSink& on_scene, const SkipSink& on_skip) {
  JP_RETURN_IF_ERROR(options.scene.validate());
  const auto start = std::chrono::steady_clock::now();
  const auto& scenarios = index.scenarios;
  const int64_t total = static_cast<int64_t>(scenarios.size());
  CacheBuildSummary summary;
  for (const auto& s : index.skipped) summary.skipped.push_back({s.path.string(), s.error});
  const int threads = preprocess_threads(options, total);

  std::atomic<int64_t> next{0}, written{0}, actors{0}, lanes{0};
  std::mutex mutex;  // summary.skipped, fatal
  std::string fatal;
  auto fail = [&](const Status& status) {
    std::lock_guard<std::mutex> lock(mutex);
    if (fatal.empty()) fatal = status.message();
    next = total;
  };
  std::unique_ptr<Progress> progress;
  if (options.show_progress) progress = std::make_unique<Progress>("preprocess", total);
  const auto worker = [&] {
    for (int64_t i = next++; i < total; i = next++) {
      const av2::ScenarioFiles& files = scenarios[static_cast<size_t>(i)];
      std::string reason;
      auto loaded = av2::load_scenario(files);
      if (!loaded) {
        reason = loaded.error();
      } else if (auto built = scene::build_simpl_scene(loaded->scenario, loaded->map, options.scene);
                 !built) {
        reason = built.error();
      } else {
        SinkResult result = on_scene(i, files, *built);
        if (!result.fatal) {
          fail(result.fatal);
        } else if (!result.skip_reason.empty()) {
          reason = std::move(result.skip_reason);
        } else {
          ++written;
          actors += built->num_actors;
          lanes += built->num_lanes;
        }
      }
      if (!reason.empty()) {
        log::warn("skipping {}: {}", files.scenario_id, reason);
        {
          std::lock_guard<std::mutex> lock(mutex);
          summary.skipped.push_back({files.scenario_id, reason});
        }
        if (on_skip) {
          if (Status status = on_skip(i, files, reason); !status) fail(status);
        }
      }
      if (progress) progress->advance();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (auto& thread : pool) thread.join();
  if (progress) progress->finish();
  if (!fatal.empty()) return Error(fatal);
  summary.scenes = written;
  summary.actors = actors;
  summary.lane_tokens = lanes;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

Expected<CacheBuildSummary> build_scene_cache(const av2::DatasetIndex& index,
                                              const std::filesystem::path& out_dir,
                                              const CacheBuildOptions& options) {
  JP_RETURN_IF_ERROR(options.scene.validate());
  JP_ASSIGN_OR_RETURN(auto writer,
                      CacheWriter::create(out_dir, options.scene,
                                          static_cast<int64_t>(index.scenarios.size()),
                                          options.scenes_per_shard));
  auto summary = preprocess_scenes(
      index, options,
      [&](int64_t sequence, const av2::ScenarioFiles&, const scene::SimplScene& scene) {
        return SinkResult{{}, writer->add(sequence, encode_cache_record(scene))};
      },
      [&](int64_t sequence, const av2::ScenarioFiles& files, const std::string& reason) {
        return writer->skip(sequence, files.scenario_id, reason);
      });
  if (!summary) return summary;
  JP_RETURN_IF_ERROR(writer->finish());
  return summary;
}

Expected<std::filesystem::path> prepare_cache(const std::filesystem::path& source,
                                              const std::filesystem::path& cache, int threads) {
  namespace fs = std::filesystem;
  if (is_scene_cache(source)) return source;
  std::error_code ec;
  if (!fs::is_directory(source, ec)) return Error(source.string() + ": no such data folder");
  if (is_scene_cache(cache)) return cache;  // preprocessed by an earlier (resumed) run
  auto index = av2::discover_dataset(source);
  if (!index) return Error(index.error());
  CacheBuildOptions options;
  options.threads = threads > 0 ? threads : 0;
  log::info("preprocessing {} scenarios of {} into {}", index->scenarios.size(), source.string(),
            cache.string());
  auto built = build_scene_cache(*index, cache, options);
  if (!built) return Error(built.error());
  if (built->scenes == 0) return Error(source.string() + ": no usable scenario");
  log::info("{} scenes cached, {} skipped", built->scenes, built->skipped.size());
  return cache;
}

Expected<std::filesystem::path> prepare_split_cache(const std::filesystem::path& data,
                                                    const std::string& split,
                                                    const std::filesystem::path& cache_root,
                                                    int threads) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!is_scene_cache(data / split) && !fs::is_directory(data / split, ec)) return fs::path();
  return prepare_cache(data / split, cache_root / split, threads);
}

std::vector<std::string> tree_splits(const std::filesystem::path& data) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const char* split : kSplitNames) {
    if (std::filesystem::is_directory(data / split, ec)) out.emplace_back(split);
  }
  return out;
}

}  // namespace jp::data
