// at::parallel_for for our kernels: the same split of [begin, end) over torch's intra-op threads,
// with the caller's thread-local state in every worker.
#pragma once

#include <ATen/Parallel.h>
#include <ATen/ThreadLocalState.h>

#include <algorithm>
#include <cstdint>
#include <thread>

namespace jp::models {

// Runs f(chunk_begin, chunk_end) over contiguous chunks of [begin, end) of at least `grain`
// items, on torch's intra-op threads (at::get_num_threads(), set by jp::models::set_num_threads),
// like at::parallel_for. ATen's OpenMP workers start with the default thread-local state: grad
// mode on, no InferenceMode, no autocast. A body that calls ATen (allocates a tensor, writes into
// an inference tensor, runs a small op) must see the caller's state instead, or it records
// autograd graphs, or fails with "Inplace update to inference tensor outside InferenceMode" on
// the workers only. Here every chunk that runs on another thread than the caller's runs under a
// copy of the caller's at::ThreadLocalState. Chunk boundaries depend only on the range, the grain
// and the thread count, so a result summed per chunk is the same from run to run at one count.
//
// The OpenMP split needs this code compiled with OpenMP (the jp_torch target adds it): without,
// at::parallel_for runs everything on the caller's thread.
template <class F>
void parallel_for(int64_t begin, int64_t end, int64_t grain, const F& f) {
  if (begin >= end) return;
  if (at::get_num_threads() <= 1 || at::in_parallel_region() || end - begin <= grain) {
    f(begin, end);
    return;
  }
  const at::ThreadLocalState state;
  const std::thread::id caller = std::this_thread::get_id();
  at::parallel_for(begin, end, grain, [&](int64_t chunk_begin, int64_t chunk_end) {
    if (std::this_thread::get_id() == caller) {
      f(chunk_begin, chunk_end);
      return;
    }
    const at::ThreadLocalStateGuard guard(state);
    f(chunk_begin, chunk_end);
  });
}

// Runs f(first, stride) on each of W = min(threads, n) workers, for the items first, first +
// stride, ... of [0, n) (stride = W): item i goes to worker i % W. For items whose cost falls
// along the range (the fused SFT's receiver rows: the actor rows, which also update their edges,
// come first) this splits the work evenly where parallel_for's contiguous chunks would give one
// thread the costly front. Which worker takes an item depends only on n and the thread count.
template <class F>
void parallel_strided(int64_t n, const F& f) {
  if (n <= 0) return;
  const int64_t workers = std::min<int64_t>(std::max(1, at::get_num_threads()), n);
  parallel_for(0, workers, 1, [&](int64_t begin, int64_t end) {
    for (int64_t w = begin; w < end; ++w) f(w, workers);
  });
}

}  // namespace jp::models
