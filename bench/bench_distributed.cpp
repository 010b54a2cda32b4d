// Data-parallel training throughput: `jointpred train` as one process and as two Gloo ranks
// (`jointpred launch --nproc 2`) on the same synthetic training set with the same global batch
// (8 scenes a step), so the runs do the same optimisation and only the split of the work differs.
//
// BM_DataParallelTrain/<ranks>/<threads per rank>/<D>: the training time of one epoch of 64
//   synthetic scenes, read from the run's metrics (train_seconds, i.e. without process start-up,
//   rendezvous and data loading), as manual time; counter scenes_per_s. D = 32: the small SIMPL
//   of configs/simpl_small.yaml; D = 128: the paper's width and four SFT layers.
//
// BM_TrainEpochAgainst/<binary>/<D>: one epoch of the same 64 scenes, one process and thread,
//   by this build's `jointpred` (binary 0) and by the one $JP_BENCH_BASELINE_BINARY names
//   (binary 1: the same program built from another commit, for a before/after of a change to the
//   trainer measured side by side in one run; skipped when unset). Manual time: train_seconds.
//
// The binary and its data live in a temporary folder made once per benchmark process.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;

int shell(const std::string& command) { return std::system((command + " >/dev/null 2>&1").c_str()); }

const fs::path& data_dir() {
  static const fs::path dir = [] {
    std::random_device device;
    const fs::path root = fs::temp_directory_path() / ("jp-bench-dist-" + std::to_string(device()));
    fs::create_directories(root);
    const std::string bin = JP_BINARY;
    if (shell(bin + " synth --out " + (root / "av2").string() +
              " --scenarios 64 --seed 3 --splits train=1.0 --quiet") != 0 ||
        shell(bin + " preprocess --data " + (root / "av2" / "train").string() + " --out " +
              (root / "cache").string() + " --threads 2") != 0) {
      std::fprintf(stderr, "bench_distributed: cannot make the synthetic data set\n");
      std::exit(1);
    }
    return root;
  }();
  return dir;
}

// One `train` run of one epoch by `binary`, ranks x threads, width d; its train_seconds and
// train_scenes from metrics.jsonl, or false when it failed.
bool train_epoch(const std::string& binary, int ranks, int threads, int64_t d, int run_index,
                 double* seconds, double* scenes) {
  const fs::path root = data_dir();
  const int64_t per_rank_batch = 8 / ranks;
  const fs::path run = root / ("run-" + std::to_string(ranks) + "-" + std::to_string(threads) +
                               "-" + std::to_string(d) + "-" + std::to_string(run_index));
  std::string command = binary + " --log-level warn ";
  if (ranks > 1) command += "launch --nproc " + std::to_string(ranks) + " -- ";
  command += "train --config " + std::string(JP_SOURCE_DIR) + "/configs/simpl_small.yaml --data " +
             (root / "cache").string() + " --out " + run.string() +
             " --set run.epochs=1 --set run.batch_size=" + std::to_string(per_rank_batch) +
             " --set model.d_embed=" + std::to_string(d) +
             (d == 128 ? " --set model.n_scene_layer=4 --set model.n_scene_head=8" : "") +
             " --threads " + std::to_string(threads) + " --no-val";  // a training set only
  if (shell(command) != 0) return false;
  std::ifstream in(run / "metrics.jsonl");
  std::string line;
  std::getline(in, line);
  const auto record = nlohmann::json::parse(line);
  *seconds = record["train_seconds"].get<double>();
  *scenes = record["train_scenes"].get<double>();
  return true;
}

int next_run_index() {
  static int index = 0;
  return index++;
}

void BM_DataParallelTrain(benchmark::State& state) {
  const int ranks = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const int64_t d = state.range(2);
  double scenes = 0;
  for (auto _ : state) {
    double seconds = 0, run_scenes = 0;
    if (!train_epoch(JP_BINARY, ranks, threads, d, next_run_index(), &seconds, &run_scenes)) {
      state.SkipWithError("jointpred train failed");
      return;
    }
    state.SetIterationTime(seconds);
    scenes += run_scenes;
  }
  state.counters["scenes_per_s"] =
      benchmark::Counter(scenes, benchmark::Counter::kIsRate);  // over the manual time
}

BENCHMARK(BM_DataParallelTrain)
    ->ArgNames({"ranks", "threads", "D"})
    ->Args({1, 1, 32})
    ->Args({1, 2, 32})
    ->Args({2, 1, 32})
    ->Args({1, 1, 128})
    ->Args({1, 2, 128})
    ->Args({2, 1, 128})
    ->UseManualTime()
    ->Iterations(2)
    ->Unit(benchmark::kMillisecond);

void BM_TrainEpochAgainst(benchmark::State& state) {
  std::string binary = JP_BINARY;
  if (state.range(0) == 1) {
    const char* baseline = std::getenv("JP_BENCH_BASELINE_BINARY");
    if (baseline == nullptr || *baseline == '\0') {
      state.SkipWithError("set JP_BENCH_BASELINE_BINARY to a jointpred binary to compare with");
      return;
    }
    binary = baseline;
  }
  const int64_t d = state.range(1);
  double scenes = 0;
  for (auto _ : state) {
    double seconds = 0, run_scenes = 0;
    if (!train_epoch(binary, 1, 1, d, next_run_index(), &seconds, &run_scenes)) {
      state.SkipWithError(("train failed: " + binary).c_str());
      return;
    }
    state.SetIterationTime(seconds);
    scenes += run_scenes;
  }
  state.counters["scenes_per_s"] = benchmark::Counter(scenes, benchmark::Counter::kIsRate);
}
// Current and baseline one after the other at each width, so that a drift of the machine's
// speed touches the pair alike; --benchmark_repetitions shows the spread.
BENCHMARK(BM_TrainEpochAgainst)
    ->ArgNames({"binary", "D"})
    ->Args({0, 32})
    ->Args({1, 32})
    ->Args({0, 128})
    ->Args({1, 128})
    ->UseManualTime()
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
