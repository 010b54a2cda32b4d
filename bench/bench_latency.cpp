// Latency of a 10 Hz online loop through jp::Predictor (the library entry point): the 8 shared
// real AV2 scenes (66-201 tokens) predicted one call at a time, in memory (scenario + map ->
// worlds: preprocessing, forward, back-transform, world assembly; no file reading), as a planner
// would call it. Each paper model at the paper's widths (D = 128, K = 6; the CVAE with K = 6
// prior samples), weights from its seeded initialisation (the time does not depend on them).
//
// BM_Latency/<model>/threads:T: one iteration = every scene once. Counters p50_ms, p99_ms,
//   max_ms over all calls (every scene, every iteration), open_ms: Predictor::open (reading the
//   checkpoint, building the model) in the same process, first_ms: the first call after it (the
//   first scene; its steady-state time is BM_MarginalSceneCost/08a8b0c9).
// BM_Latency/<model>/threads:T/bf16 (CPUs with AVX512-BF16): the same with
//   PredictorOptions::precision = "bf16"; counter max_dev_m: the largest difference of a world
//   coordinate from the fp32 Predictor's, over every scene (metres).
// BM_MarginalSceneCost/<scene>: SIMPL's call for one scene (the marginal cost of one more real
//   scene in `jointpred predict`, file reading aside) next to the reference's preprocessing +
//   forward of the same scene (docs/simpl-spec.md §9 Table 3, (a) driver + (c) forward): ratio.
// Command: OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 build/bin/bench_latency (JP_SHARED_DIR).
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "jp/models/layers/sft_kernels.h"
#include "jp/models/model_factory.h"
#include "jp/predict/session.h"
#include "jp/serialize/checkpoint.h"
#include "jp/train/train_config.h"
#include "shared_scenes.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const char* const kModels[] = {"marginal_recombination", "joint_loss", "multi_mlp",
                               "anchor_transformer", "cvae_small_beta"};

// docs/simpl-spec.md §9 Table 3: (a) preprocessing driver + (c) forward, ms, per scenario.
const std::map<std::string, double> kReferenceMs = {
    {"08a8b0c9", 178.17 + 69.01},  {"0a0a2bb7", 183.63 + 182.20}, {"0a0af725", 160.93 + 654.53},
    {"0a1e6f0a", 251.99 + 189.03}, {"194e339a", 218.34 + 96.25},  {"24520ce8", 496.79 + 206.01},
    {"624a047f", 329.68 + 187.45}, {"7f0ffcc2", 186.79 + 308.47},
};

const jp::bench::SharedScenes& shared() {
  static const jp::bench::SharedScenes scenes = jp::bench::load_shared_scenes("jp-bench-latency");
  return scenes;
}

std::map<std::string, fs::path>& made_checkpoints() {
  static std::map<std::string, fs::path> made;
  return made;
}

// A jointpred checkpoint of the paper model `name`, seeded initialisation, in a temp folder.
fs::path checkpoint_of(const std::string& name) {
  auto& made = made_checkpoints();
  if (auto it = made.find(name); it != made.end()) return it->second;
  auto config = jp::train::load_train_config("paper/" + name, {});
  if (!config) throw std::runtime_error(config.error());
  torch::manual_seed(0);
  auto model = jp::models::make_model(config->model);
  jp::serialize::TrainingCheckpoint checkpoint;
  checkpoint.config_text = jp::train::dump_train_config(*config);
  checkpoint.model = jp::serialize::module_state_dict(*model);
  checkpoint.lr_schedule.name = "none";
  const fs::path path = shared().cache_dir.parent_path() /
                        ("jp-bench-latency-" + name + "-" + std::to_string(::getpid()) + ".ckpt");
  if (jp::Status status = jp::serialize::save_checkpoint(path, checkpoint); !status) {
    throw std::runtime_error(status.message());
  }
  made[name] = path;
  return path;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  return v[i];
}

void BM_Latency(benchmark::State& state, std::string name, int threads, std::string precision) {
  if (!shared().error.empty()) {
    state.SkipWithError(("shared scenes: " + shared().error + " (set JP_SHARED_DIR)").c_str());
    return;
  }
  const fs::path ckpt = checkpoint_of(name);
  jp::PredictorOptions options;
  options.threads = threads;
  options.precision = precision;
  const auto t0 = Clock::now();
  auto predictor = jp::Predictor::open(ckpt, options);
  const double open_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  if (!predictor) {
    state.SkipWithError(predictor.error().c_str());
    return;
  }
  const auto& scenarios = shared().scenarios;
  const auto first = Clock::now();
  (void)predictor->predict(scenarios.front().scenario, scenarios.front().map);
  const double first_ms = std::chrono::duration<double, std::milli>(Clock::now() - first).count();
  for (const auto& s : scenarios) (void)predictor->predict(s.scenario, s.map);  // warm-up
  std::vector<double> ms;
  for (auto _ : state) {
    for (const auto& s : scenarios) {
      const auto start = Clock::now();
      auto worlds = predictor->predict(s.scenario, s.map);
      ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
      if (!worlds) {
        state.SkipWithError(worlds.error().c_str());
        return;
      }
      benchmark::DoNotOptimize(worlds->pred_W.data());
    }
  }
  state.counters["p50_ms"] = percentile(ms, 0.50);
  state.counters["p99_ms"] = percentile(ms, 0.99);
  state.counters["max_ms"] = *std::max_element(ms.begin(), ms.end());
  state.counters["open_ms"] = open_ms;
  state.counters["first_ms"] = first_ms;
  state.counters["calls"] = static_cast<double>(ms.size());
  if (precision != "fp32") {
    // How far the worlds move from fp32's: the largest coordinate difference over every scene.
    options.precision = "fp32";
    auto fp32 = jp::Predictor::open(ckpt, options);
    if (!fp32) {
      state.SkipWithError(fp32.error().c_str());
      return;
    }
    double dev = 0;
    for (const auto& s : scenarios) {
      auto a = predictor->predict(s.scenario, s.map);
      auto b = fp32->predict(s.scenario, s.map);
      if (!a || !b) continue;
      for (size_t i = 0; i < a->pred_W.size(); ++i) {
        dev = std::max(dev, std::abs(a->pred_W[i] - b->pred_W[i]));
      }
    }
    state.counters["max_dev_m"] = dev;
  }
  state.SetLabel(name + (precision == "fp32" ? "" : " " + precision));
}

void BM_MarginalSceneCost(benchmark::State& state, size_t index) {
  if (!shared().error.empty()) {
    state.SkipWithError(("shared scenes: " + shared().error).c_str());
    return;
  }
  static auto predictor = jp::Predictor::open(checkpoint_of("marginal_recombination"));
  if (!predictor) {
    state.SkipWithError(predictor.error().c_str());
    return;
  }
  const auto& s = shared().scenarios[index];
  (void)predictor->predict(s.scenario, s.map);
  for (auto _ : state) {
    auto worlds = predictor->predict(s.scenario, s.map);
    benchmark::DoNotOptimize(worlds->pred_W.data());
  }
  const auto ref = kReferenceMs.find(s.scenario.scenario_id.substr(0, 8));
  if (ref != kReferenceMs.end()) {
    state.counters["ref_ms"] = ref->second;
    state.counters["ratio"] =
        benchmark::Counter(ref->second * 1e-3, benchmark::Counter::kIsIterationInvariantRate);
  }
  state.counters["tokens"] = static_cast<double>(shared().scenes[index].num_tokens());
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  if (!shared().error.empty()) {
    std::fprintf(stderr, "bench_latency: %s (set JP_SHARED_DIR)\n", shared().error.c_str());
    return 1;
  }
  std::vector<std::string> precisions = {"fp32"};
  if (jp::models::kernels::isa_supported(jp::models::kernels::KernelIsa::kAvx512Bf16)) {
    precisions.push_back("bf16");
  }
  for (const auto& precision : precisions) {
    for (const char* model : kModels) {
      for (int threads : {1, 2}) {
        std::string name =
            std::string("BM_Latency/") + model + "/threads:" + std::to_string(threads);
        if (precision != "fp32") name += "/" + precision;
        benchmark::RegisterBenchmark(name.c_str(), BM_Latency, std::string(model), threads,
                                     precision)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime()
            ->MinTime(1.0);
      }
    }
  }
  for (size_t i = 0; i < shared().scenarios.size(); ++i) {
    const std::string name =
        "BM_MarginalSceneCost/" + shared().scenarios[i].scenario.scenario_id.substr(0, 8);
    benchmark::RegisterBenchmark(name.c_str(), BM_MarginalSceneCost, i)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  for (const auto& [name, path] : made_checkpoints()) fs::remove(path, ec);
  fs::remove_all(shared().cache_dir, ec);
  return 0;
}
