// SIMPL scene preprocessing and cache loading per shared scenario, one thread.
//   BM_BuildScene/<id>:     Scenario + StaticMap in memory -> SimplScene (selection, frames,
//                           lane tokens, ACTORS/LANES, RPE). Reference: ArgoPreprocAV2.process.
//   BM_BuildSceneRpe/<id>:  the RPE alone (part of BM_BuildScene).
//   BM_CacheGet/<id>:       SceneDataset::get (decompress the record) + its RPE (data::scene_rpe,
//                           what collate adds per scene). Reference: AV2Dataset.__getitem__
//                           (pickle load + RPE).
//   BM_CacheGetVerify/<id>: decode with the record checksum checked (the first read of a record
//                           in a process; BM_CacheGet is every later read).
//   BM_Loader/workers:W:    data::BatchLoader over a 512-scene epoch of the shared scenes
//                           (shuffled, flip augmentation on), batch 16 (the paper's per-GPU batch):
//                           whole collated batches with targets and RPE. workers:0 collates on the
//                           benchmark's thread, workers:1 on one worker thread while this one
//                           waits: both are one core's work. Counter scenes_per_s; record_kb is
//                           the cache's mean stored record.
// Target (issue): >= 100x faster than the reference medians of docs/simpl-spec.md §9 Table 3
// (process 178.89 ms, __getitem__ 1.15 ms). Counters: ref_ms and speedup vs the per-scenario
// reference times below (from docs/simpl-spec.md §9 Table 3, same kind of 2-vCPU machine, 1 thread).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/data/batch_loader.h"
#include "jp/data/collate.h"
#include "jp/data/scene_cache.h"
#include "jp/data/scene_dataset.h"
#include "jp/scene/rpe.h"
#include "jp/scene/simpl_scene.h"
#include "shared_scenes.h"

namespace {

namespace fs = std::filesystem;

struct ReferenceMs {
  double process;  // ArgoPreprocAV2.process
  double getitem;  // dataset __getitem__
};

// docs/simpl-spec.md §9 Table 3, per scenario (first 8 hex digits of the id).
const std::map<std::string, ReferenceMs> kReference = {
    {"08a8b0c9", {158.79, 0.81}}, {"0a0a2bb7", {158.60, 1.04}}, {"0a0af725", {153.29, 2.12}},
    {"0a1e6f0a", {232.58, 1.14}}, {"194e339a", {199.00, 0.91}}, {"24520ce8", {460.07, 1.26}},
    {"624a047f", {314.72, 1.15}}, {"7f0ffcc2", {123.23, 1.39}},
};

struct Fixture {
  std::vector<jp::av2::LoadedScenario> scenarios;
  std::vector<jp::scene::SimplScene> scenes;
  fs::path cache_dir;
  std::unique_ptr<jp::data::SceneDataset> dataset;
  std::string error;
};

Fixture& fixture() {
  static Fixture f = [] {
    Fixture out;
    jp::bench::SharedScenes shared = jp::bench::load_shared_scenes("jp-bench-cache");
    out.scenarios = std::move(shared.scenarios);
    out.scenes = std::move(shared.scenes);
    out.cache_dir = shared.cache_dir;
    out.error = shared.error;
    if (!out.error.empty()) return out;
    auto dataset = jp::data::SceneDataset::open(out.cache_dir);
    if (!dataset) {
      out.error = dataset.error();
      return out;
    }
    out.dataset = std::make_unique<jp::data::SceneDataset>(std::move(dataset).value());
    return out;
  }();
  return f;
}

void set_counters(benchmark::State& state, double reference_ms, double n_tokens) {
  state.counters["ref_ms"] = reference_ms;
  state.counters["tokens"] = n_tokens;
  // speedup = reference time / our mean time per iteration (computed from the rate counter).
  state.counters["speedup"] =
      benchmark::Counter(reference_ms * 1e-3, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_BuildScene(benchmark::State& state, size_t index, double reference_ms) {
  const Fixture& f = fixture();
  const auto& loaded = f.scenarios[index];
  for (auto _ : state) {
    auto scene = jp::scene::build_simpl_scene(loaded.scenario, loaded.map);
    benchmark::DoNotOptimize(scene);
  }
  set_counters(state, reference_ms, f.scenes[index].num_tokens());
}

void BM_BuildSceneRpe(benchmark::State& state, size_t index) {
  const jp::scene::SimplScene& s = fixture().scenes[index];
  std::vector<float> ctrs(s.actor_ctrs_S), vecs(s.actor_vecs_S);
  ctrs.insert(ctrs.end(), s.lane_ctrs_S.begin(), s.lane_ctrs_S.end());
  vecs.insert(vecs.end(), s.lane_vecs_S.begin(), s.lane_vecs_S.end());
  std::vector<float> rpe(s.rpe.size());
  for (auto _ : state) {
    jp::scene::compute_rpe(ctrs, vecs, rpe.data());
    benchmark::DoNotOptimize(rpe.data());
  }
  state.counters["tokens"] = s.num_tokens();
}

void BM_CacheGet(benchmark::State& state, size_t index, double reference_ms) {
  const Fixture& f = fixture();
  for (auto _ : state) {
    auto scene = f.dataset->get(static_cast<int64_t>(index));
    torch::Tensor rpe = jp::data::scene_rpe(*scene);
    benchmark::DoNotOptimize(scene);
    benchmark::DoNotOptimize(rpe.data_ptr());
  }
  set_counters(state, reference_ms, f.scenes[index].num_tokens());
}

void BM_Loader(benchmark::State& state) {
  const Fixture& f = fixture();
  jp::data::SceneDatasetOptions options;
  options.augment = true;
  options.seed = 1;
  auto dataset = jp::data::SceneDataset::open(f.cache_dir, options);
  if (!dataset) {
    state.SkipWithError(dataset.error().c_str());
    return;
  }
  constexpr int64_t kEpoch = 512, kBatch = 16;
  const auto batches = jp::bench::random_batches(kEpoch / kBatch, kBatch, dataset->size(), 12345);
  jp::data::LoaderOptions loader_options;
  loader_options.workers = static_cast<int>(state.range(0));
  int64_t scenes = 0;
  for (auto _ : state) {
    jp::data::BatchLoader loader(*dataset, batches, loader_options);
    while (loader.remaining() > 0) {
      auto batch = loader.next();
      if (!batch) {
        state.SkipWithError(batch.error().c_str());
        return;
      }
      scenes += batch->inputs.batch_size();
      benchmark::DoNotOptimize(batch->inputs.rpe.back().data_ptr());
    }
  }
  state.counters["scenes_per_s"] = benchmark::Counter(static_cast<double>(scenes),
                                                      benchmark::Counter::kIsRate);
  uint64_t cache_bytes = 0;
  for (const auto& entry : fs::directory_iterator(f.cache_dir)) {
    if (entry.path().extension() == ".jps") cache_bytes += entry.file_size();
  }
  state.counters["record_kb"] =
      static_cast<double>(cache_bytes) / static_cast<double>(dataset->size()) / 1000.0;
}

// The cost of the record checksum (XXH3-64 over every byte of the record), paid on the first
// read of a record in a process: the same decode as BM_CacheGet, with the check each time.
void BM_CacheGetVerify(benchmark::State& state, size_t index) {
  const Fixture& f = fixture();
  const std::vector<uint8_t> record = jp::data::encode_cache_record(f.scenes[index]);
  for (auto _ : state) {
    auto scene = jp::data::decode_cache_record(record, "bench", 0, true);
    benchmark::DoNotOptimize(scene);
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(record.size()));
  state.counters["record_kb"] = static_cast<double>(record.size()) / 1024.0;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const Fixture& f = fixture();
  if (!f.error.empty()) {
    std::fprintf(stderr, "bench_scene: %s (set JP_SHARED_DIR)\n", f.error.c_str());
    return 1;
  }
  for (size_t i = 0; i < f.scenes.size(); ++i) {
    const std::string id = f.scenes[i].scenario_id.substr(0, 8);
    const auto ref = kReference.count(id) ? kReference.at(id) : ReferenceMs{0.0, 0.0};
    benchmark::RegisterBenchmark(("BM_BuildScene/" + id).c_str(), BM_BuildScene, i, ref.process)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_BuildSceneRpe/" + id).c_str(), BM_BuildSceneRpe, i)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("BM_CacheGet/" + id).c_str(), BM_CacheGet, i, ref.getitem)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("BM_CacheGetVerify/" + id).c_str(), BM_CacheGetVerify, i)
        ->Unit(benchmark::kMicrosecond);
  }
  benchmark::RegisterBenchmark("BM_Loader", BM_Loader)
      ->ArgName("workers")
      ->Arg(0)
      ->Arg(1)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  fs::remove_all(f.cache_dir, ec);
  return 0;
}
