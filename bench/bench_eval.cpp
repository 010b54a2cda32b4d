// Evaluation and joint assembly per scenario, one core: AV2 metrics of one K = 6 forecast, and
// marginal recombination (paper model (1)) of A actors with M = 6 modes into K = 6 worlds, for
// A = 2..60 scored actors. The recombination cost is to be compared with the SIMPL forward pass
// (reference median 188 ms per scene on this kind of machine, docs/simpl-spec.md §9).
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "jp/eval/metrics.h"
#include "jp/joint/recombination.h"

namespace {

constexpr int kModes = 6;
constexpr int kWorlds = 6;
constexpr int kSteps = jp::eval::kNumFutureSteps;

// A marginal prediction of `num_actors` actors spread over a 200 m square, with softmax-like
// probabilities and smooth trajectories, plus complete ground truth.
jp::joint::MarginalForecast make_marginal(int num_actors, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  jp::joint::MarginalForecast m;
  m.scenario_id = "bench";
  for (int a = 0; a < num_actors; ++a) m.track_ids.push_back(std::to_string(a));
  m.num_modes = kModes;
  m.probs.resize(static_cast<size_t>(num_actors) * kModes);
  m.traj_W.resize(static_cast<size_t>(num_actors) * kModes * kSteps * 2);
  jp::eval::GroundTruth gt;
  gt.positions_W.resize(static_cast<size_t>(num_actors) * kSteps * 2);
  gt.valid.assign(static_cast<size_t>(num_actors) * kSteps, 1);
  for (int a = 0; a < num_actors; ++a) {
    double sum = 0.0;
    for (int k = 0; k < kModes; ++k) sum += m.probs[a * kModes + k] = 0.05 + unit(rng);
    for (int k = 0; k < kModes; ++k) m.probs[a * kModes + k] /= sum;
    const double x0 = 200.0 * unit(rng), y0 = 200.0 * unit(rng);
    const double vx = 2.0 * unit(rng) - 1.0, vy = 2.0 * unit(rng) - 1.0;
    for (int t = 0; t < kSteps; ++t) {
      gt.positions_W[(a * kSteps + t) * 2] = x0 + vx * t;
      gt.positions_W[(a * kSteps + t) * 2 + 1] = y0 + vy * t;
      for (int k = 0; k < kModes; ++k) {
        const size_t i = ((static_cast<size_t>(a) * kModes + k) * kSteps + t) * 2;
        m.traj_W[i] = x0 + (vx + 0.1 * (k - 2.5)) * t;
        m.traj_W[i + 1] = y0 + (vy + 0.05 * k) * t;
      }
    }
  }
  m.gt = std::move(gt);
  return m;
}

void BM_TopKJointModes(benchmark::State& state) {
  const auto m = make_marginal(static_cast<int>(state.range(0)), 1);
  for (auto _ : state) {
    auto top = jp::joint::top_k_joint_modes(m.probs, m.num_actors(), kModes, kWorlds);
    benchmark::DoNotOptimize(top);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TopKJointModes)
    ->Arg(2)
    ->Arg(6)
    ->Arg(10)
    ->Arg(30)
    ->Arg(60)
    ->Unit(benchmark::kMicrosecond);

// Beam search plus gathering the K worlds' trajectories into a Forecast.
void BM_Recombine(benchmark::State& state) {
  const auto m = make_marginal(static_cast<int>(state.range(0)), 2);
  for (auto _ : state) {
    auto forecast = jp::joint::recombine(m, kWorlds);
    benchmark::DoNotOptimize(forecast);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Recombine)->Arg(2)->Arg(6)->Arg(10)->Arg(30)->Arg(60)->Unit(benchmark::kMicrosecond);

void BM_AssembleNaive(benchmark::State& state) {
  const auto m = make_marginal(static_cast<int>(state.range(0)), 3);
  for (auto _ : state) {
    auto forecast = jp::joint::assemble_naive(m, kWorlds);
    benchmark::DoNotOptimize(forecast);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AssembleNaive)->Arg(2)->Arg(10)->Arg(30)->Arg(60)->Unit(benchmark::kMicrosecond);

// Exhaustive enumeration of all M^A combinations (what the beam search avoids).
void BM_TopKJointModesExhaustive(benchmark::State& state) {
  const auto m = make_marginal(static_cast<int>(state.range(0)), 4);
  for (auto _ : state) {
    auto top = jp::joint::top_k_joint_modes_exhaustive(m.probs, m.num_actors(), kModes, kWorlds);
    benchmark::DoNotOptimize(top);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TopKJointModesExhaustive)->DenseRange(2, 7)->Unit(benchmark::kMicrosecond);

// All single-agent and multi-world metrics of one recombined scenario (incl. validation and
// the O(A^2 K T) collision test).
void BM_EvaluateScenario(benchmark::State& state) {
  const auto forecast = jp::joint::recombine(make_marginal(static_cast<int>(state.range(0)), 5));
  for (auto _ : state) {
    auto metrics = jp::eval::evaluate_scenario(forecast);
    if (!metrics) state.SkipWithError(metrics.error().c_str());
    benchmark::DoNotOptimize(metrics);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EvaluateScenario)
    ->Arg(2)
    ->Arg(6)
    ->Arg(10)
    ->Arg(30)
    ->Arg(60)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
