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
#include "jp/scene/simpl_scene.h"

namespace jp::data {

bool is_scene_cache(const std::filesystem::path& dir) {
  std::error_code ec;
  return std::filesystem::is_regular_file(dir / kCacheManifestName, ec);
}

Expected<CacheBuildSummary> build_scene_cache(const av2::DatasetIndex& index,
                                              const std::filesystem::path& out_dir,
                                              const CacheBuildOptions& options) {
  JP_RETURN_IF_ERROR(options.scene.validate());
  const auto start = std::chrono::steady_clock::now();
  const auto& scenarios = index.scenarios;
  const int64_t total = static_cast<int64_t>(scenarios.size());
  CacheBuildSummary summary;
  for (const auto& s : index.skipped) summary.skipped.push_back({s.path.string(), s.error});
  JP_ASSIGN_OR_RETURN(auto writer, CacheWriter::create(out_dir, options.scene, total,
                                                       options.scenes_per_shard));
  const int64_t hardware = std::max(1u, std::thread::hardware_concurrency());
  const int threads = static_cast<int>(
      std::clamp<int64_t>(options.threads > 0 ? options.threads : hardware, 1,
                          std::max<int64_t>(total, 1)));

  std::atomic<int64_t> next{0}, written{0}, actors{0}, lanes{0};
  std::mutex mutex;  // summary.skipped, fatal
  std::string fatal;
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
      } else if (Status status = writer->add(i, encode_cache_record(*built)); !status) {
        std::lock_guard<std::mutex> lock(mutex);
        if (fatal.empty()) fatal = status.message();
        next = total;
      } else {
        ++written;
        actors += built->num_actors;
        lanes += built->num_lanes;
      }
      if (!reason.empty()) {
        log::warn("skipping {}: {}", files.scenario_id, reason);
        Status status = writer->skip(i, files.scenario_id, reason);
        std::lock_guard<std::mutex> lock(mutex);
        summary.skipped.push_back({files.scenario_id, reason});
        if (!status && fatal.empty()) {
          fatal = status.message();
          next = total;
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
  JP_RETURN_IF_ERROR(writer->finish());
  summary.scenes = written;
  summary.actors = actors;
  summary.lane_tokens = lanes;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace jp::data
