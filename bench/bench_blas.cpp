// The OpenBLAS start-up state (see jp::models::set_num_threads): the same sgemm shapes (through
// at::mm, 1 thread) timed before and after one priming GEMM, in one process. Benchmarks run in
// registration order, so every `cold/...` case runs before the priming and every `primed/...`
// case after it. This binary deliberately sets the thread counts without jp::models (which would
// prime at once). Counter: GFLOP/s. `BM_PackedGemm/<isa>/...` runs the same shapes through the
// fused SFT path's own GEMM kernel (jp::models::kernels::gemm, B packed once) for each ISA this
// CPU supports (avx512-bf16: the bfloat16 products, KernelIsa::kAvx512Bf16), after the primed
// cases.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <string>
#include <tuple>
#include <vector>

#include "jp/core/threads.h"  // set_blas_num_threads only; jp::models would prime
#include "jp/models/layers/sft_kernels.h"

namespace {

// (M, K, N) of row-major C[M, N] = A[M, K] B[K, N]: ActorNet's convolution GEMMs at 16 actors,
// the fused SFT's per-tile GEMM (384 pair rows) and its full-scene equivalent at N = 80.
const std::vector<std::tuple<int64_t, int64_t, int64_t>> kShapes = {
    {768, 384, 128}, {768, 192, 128}, {192, 768, 256},
    {96, 768, 256},  {384, 128, 128}, {6400, 128, 128}};

void run_gemm(benchmark::State& state, int64_t m, int64_t k, int64_t n, bool prime) {
  if (prime) {
    static const bool primed = [] {
      (void)at::mm(at::zeros({64, 128}), at::zeros({128, 1024}));
      return true;
    }();
    (void)primed;
  }
  c10::InferenceMode guard;
  auto a = torch::randn({m, k});
  auto b = torch::randn({k, n});
  auto c = torch::empty({m, n});
  at::mm_out(c, a, b);
  for (auto _ : state) {
    at::mm_out(c, a, b);
    benchmark::DoNotOptimize(c.data_ptr());
  }
  // kIsRate divides by the elapsed seconds: GFLOP per second.
  state.counters["gflops"] = benchmark::Counter(
      2e-9 * static_cast<double>(m * k * n) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

void run_packed_gemm(benchmark::State& state, int64_t m, int64_t k, int64_t n,
                     jp::models::kernels::KernelIsa isa) {
  auto a = torch::randn({m, k});
  auto w = torch::randn({n, k});  // a Linear weight: B = W^T
  auto c = torch::empty({m, n});
  const auto packed = jp::models::kernels::pack_linear_weight(w.data_ptr<float>(), n, k, k, isa);
  for (auto _ : state) {
    jp::models::kernels::gemm(a.data_ptr<float>(), m, packed, c.data_ptr<float>());
    benchmark::DoNotOptimize(c.data_ptr());
  }
  state.counters["gflops"] = benchmark::Counter(
      2e-9 * static_cast<double>(m * k * n) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

}  // namespace

int main(int argc, char** argv) {
  at::set_num_threads(1);
  jp::set_blas_num_threads(1);
  for (bool prime : {false, true}) {
    for (const auto& [m, k, n] : kShapes) {
      const std::string name = std::string(prime ? "BM_Sgemm/primed/" : "BM_Sgemm/cold/") +
                               std::to_string(m) + "x" + std::to_string(k) + "x" +
                               std::to_string(n);
      benchmark::RegisterBenchmark(name.c_str(), [m = m, k = k, n = n, prime](
                                                     benchmark::State& state) {
        run_gemm(state, m, k, n, prime);
      })->UseRealTime();
    }
  }
  using jp::models::kernels::KernelIsa;
  for (KernelIsa isa :
       {KernelIsa::kAvx512Bf16, KernelIsa::kAvx512, KernelIsa::kAvx2, KernelIsa::kGeneric}) {
    if (!jp::models::kernels::isa_supported(isa)) continue;
    for (const auto& [m, k, n] : kShapes) {
      const std::string name = std::string("BM_PackedGemm/") +
                               jp::models::kernels::isa_name(isa) + "/" + std::to_string(m) +
                               "x" + std::to_string(k) + "x" + std::to_string(n);
      benchmark::RegisterBenchmark(name.c_str(), [m = m, k = k, n = n, isa](
                                                     benchmark::State& state) {
        run_packed_gemm(state, m, k, n, isa);
      })->UseRealTime();
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
