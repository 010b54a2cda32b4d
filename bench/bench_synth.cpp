// Synthetic scenario generation per scenario on one core (one thread): generate only (layout,
// traffic simulation, plausibility checks, roles, tracking noise, map), and generate + write the
// AV2 files (parquet + map JSON). Target (issue "Synthetic AV2-format interaction scenarios"):
// at least 200 scenarios per second.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "jp/synth/dataset_writer.h"

namespace {

jp::synth::GeneratorConfig bench_config() {
  jp::synth::GeneratorConfig config;
  config.seed = 2024;
  return config;
}

void BM_GenerateScenario(benchmark::State& state) {
  const jp::synth::ScenarioGenerator generator(bench_config());
  int64_t index = 0;
  for (auto _ : state) {
    jp::synth::GeneratedScenario generated = generator.generate(index++);
    benchmark::DoNotOptimize(generated);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("scenarios/s = items_per_second");
}
BENCHMARK(BM_GenerateScenario)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_GenerateAndWriteScenario(benchmark::State& state) {
  const jp::synth::ScenarioGenerator generator(bench_config());
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("jp-bench-synth-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  int64_t index = 0;
  for (auto _ : state) {
    const jp::synth::GeneratedScenario generated = generator.generate(index++);
    const jp::Status status = jp::synth::write_scenario_folder(generated, dir, false);
    if (!status) state.SkipWithError(status.message().c_str());
    state.PauseTiming();
    std::filesystem::remove_all(dir / generated.scenario.scenario_id);
    state.ResumeTiming();
  }
  std::filesystem::remove_all(dir);
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("scenarios/s = items_per_second");
}
BENCHMARK(BM_GenerateAndWriteScenario)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
