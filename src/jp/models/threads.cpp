#include "jp/models/threads.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <c10/util/Exception.h>

#include <algorithm>
#include <mutex>
#include <thread>

#include "jp/core/check.h"
#include "jp/core/log.h"
#include "jp/core/malloc_tuning.h"
#include "jp/core/threads.h"

namespace jp::models {

namespace {

// OpenBLAS 0.3.21 (Debian bookworm), measured on a Zen 1 EPYC: until the process has run one
// GEMM like 64 x 128 times 128 x 1024, GEMMs with K >= 192 (ActorNet's convolutions) run at a
// third to a half of their speed, in every thread, for the rest of the process; the K = 128
// GEMMs of the fused SFT are not affected. The cause is unknown. One such GEMM (16 MFLOP, well
// under a millisecond) at start-up removes the effect; bench_blas and BENCHMARKS.md ("OpenBLAS
// start-up state") have the numbers.
void prime_blas() {
  auto a = at::zeros({64, 128});
  auto b = at::zeros({128, 1024});
  (void)at::mm(a, b);
}

}  // namespace

int resolve_threads(int requested) {
  if (requested > 0) return requested;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void set_num_threads(int threads) {
  JP_CHECK(threads >= 1, "set_num_threads: threads must be >= 1, got ", threads);
  tune_malloc_for_tensors();
  static std::once_flag interop_once;
  std::call_once(interop_once, [] {
    try {
      at::set_num_interop_threads(1);
    } catch (const c10::Error& error) {
      log::debug("inter-op threads already fixed: {}", error.what_without_backtrace());
    }
  });
  at::set_num_threads(threads);
  // OpenBLAS always single-threaded: the parallel work runs on torch's pool (our kernels tile
  // over it, ATen splits its loops), and OpenBLAS's own workers, spinning at their barriers next
  // to torch's spinning OpenMP threads, made two threads several times slower than one
  // (BENCHMARKS.md, "Training: the fused training path": a real training batch 1660 ms at two
  // threads with both pools at 2, 383 ms with OpenBLAS at 1, 416 ms at one thread).
  set_blas_num_threads(1);
  warn_if_reference_blas();
  static std::once_flag prime_once;
  std::call_once(prime_once, prime_blas);
}

}  // namespace jp::models
