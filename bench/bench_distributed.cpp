// Data-parallel training throughput: `jointpred train` as one process and as two Gloo ranks
// (`jointpred launch --nproc 2`) on the same synthetic training set with the same global batch
// (8 scenes a step), so the runs do the same optimisation and only the split of the work differs.
//
// BM_DataParallelTrain/<ranks>/<threads per rank>/<D>: the training time of one epoch of 64
//   synthetic scenes, read from the run's metrics (train_seconds, i.e. without process start-up,
//   rendezvous and data loading), as manual time; counter scenes_per_s. D = 32: the small SIMPL
//   of configs/simpl_small.yaml; D = 128: the paper's width and four SFT layers.
//
// The binary and its data live in a temporary folder made once per benchmark process.
#include <benchmark/benchmark.h>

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

void BM_DataParallelTrain(benchmark::State& state) {
  const int ranks = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const int64_t d = state.range(2);
  const int64_t per_rank_batch = 8 / ranks;
  const fs::path root = data_dir();
  int run_index = 0;
  double scenes = 0;
  for (auto _ : state) {
    const fs::path run = root / ("run-" + std::to_string(ranks) + "-" + std::to_string(threads) +
                                 "-" + std::to_string(d) + "-" + std::to_string(run_index++));
    std::string command = std::string(JP_BINARY) + " --log-level warn ";
    if (ranks > 1) command += "launch --nproc " + std::to_string(ranks) + " -- ";
    command += "train --config " + std::string(JP_SOURCE_DIR) + "/configs/simpl_small.yaml --data " +
               (root / "cache").string() + " --out " + run.string() +
               " --set run.epochs=1 --set run.batch_size=" + std::to_string(per_rank_batch) +
               " --set model.d_embed=" + std::to_string(d) +
               (d == 128 ? " --set model.n_scene_layer=4 --set model.n_scene_head=8" : "") +
               " --threads " + std::to_string(threads);
    if (shell(command) != 0) {
      state.SkipWithError(("failed: " + command).c_str());
      return;
    }
    std::ifstream in(run / "metrics.jsonl");
    std::string line;
    std::getline(in, line);
    const auto record = nlohmann::json::parse(line);
    state.SetIterationTime(record["train_seconds"].get<double>());
    scenes += record["train_scenes"].get<double>();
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

}  // namespace

BENCHMARK_MAIN();
