// Scenario + map loading per scenario, from files (warm page cache), one core.
// Target (issue "Foundation"): at least 500 scenarios per second for scenario + map loading.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "jp/av2/dataset.h"

namespace {

std::vector<jp::av2::ScenarioFiles> shared_scenarios() {
  std::filesystem::path root;
  if (const char* env = std::getenv("JP_SHARED_DIR")) {
    root = env;
  } else {
    root = std::filesystem::path(JP_SOURCE_DIR).parent_path() / "shared";
  }
  auto index = jp::av2::discover_dataset(root / "data" / "av2");
  return index ? index->scenarios : std::vector<jp::av2::ScenarioFiles>{};
}

void BM_LoadScenarioAndMap(benchmark::State& state) {
  const auto scenarios = shared_scenarios();
  if (scenarios.empty()) {
    state.SkipWithError("shared data not found (set JP_SHARED_DIR)");
    return;
  }
  size_t i = 0;
  for (auto _ : state) {
    auto loaded = jp::av2::load_scenario(scenarios[i++ % scenarios.size()]);
    if (!loaded) state.SkipWithError(loaded.error().c_str());
    benchmark::DoNotOptimize(loaded);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("scenarios/s = items_per_second");
}
BENCHMARK(BM_LoadScenarioAndMap)->Unit(benchmark::kMicrosecond);

void BM_LoadScenarioOnly(benchmark::State& state) {
  const auto scenarios = shared_scenarios();
  if (scenarios.empty()) {
    state.SkipWithError("shared data not found (set JP_SHARED_DIR)");
    return;
  }
  size_t i = 0;
  for (auto _ : state) {
    auto loaded = jp::av2::Scenario::load(scenarios[i++ % scenarios.size()].scenario_path);
    benchmark::DoNotOptimize(loaded);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LoadScenarioOnly)->Unit(benchmark::kMicrosecond);

void BM_LoadMapOnly(benchmark::State& state) {
  const auto scenarios = shared_scenarios();
  if (scenarios.empty()) {
    state.SkipWithError("shared data not found (set JP_SHARED_DIR)");
    return;
  }
  size_t i = 0;
  for (auto _ : state) {
    auto loaded = jp::av2::StaticMap::load(scenarios[i++ % scenarios.size()].map_path);
    benchmark::DoNotOptimize(loaded);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LoadMapOnly)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
