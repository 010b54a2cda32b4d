// How our kernels use torch's intra-op threads: at::parallel_for with the caller's thread-local
// state in every worker (parallel_for), and work sharing over it (parallel_dynamic,
// parallel_chunks).
#pragma once

#include <ATen/Parallel.h>
#include <ATen/ThreadLocalState.h>

#include <algorithm>
#include <atomic>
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

// The items of a parallel_dynamic call: each worker takes the next untaken item until none is
// left.
class WorkQueue {
 public:
  explicit WorkQueue(int64_t items) : items_(items) {}
  // The next item into `item`; false when every item has been taken.
  bool take(int64_t& item) {
    item = next_.fetch_add(1, std::memory_order_relaxed);
    return item < items_;
  }

 private:
  const int64_t items_;
  std::atomic<int64_t> next_{0};
};

// Runs worker(queue) on each of min(threads, n) threads; the workers share one queue of the items
// 0 .. n - 1 and take them one at a time (work sharing): a thread that is slowed down (the
// vCPUs of a shared VM run at different speeds from one moment to the next, measured at up to
// 1.5x apart on one process's two threads: BENCHMARKS.md) takes fewer items instead of holding
// up the others, and items of unequal cost (the fused SFT's actor rows, which also update their
// edges) even out. Which thread computes an item varies from run to run: use it for items whose
// results do not depend on it (each writes its own rows), or keep one sum per item and add them
// in item order (the fused training path's per-block gradient sums do).
template <class F>
void parallel_dynamic(int64_t n, const F& worker) {
  if (n <= 0) return;
  WorkQueue queue(n);
  const int64_t workers = std::min<int64_t>(std::max(1, at::get_num_threads()), n);
  parallel_for(0, workers, 1, [&](int64_t begin, int64_t end) {
    for (int64_t w = begin; w < end; ++w) worker(queue);
  });
}

// f(chunk_begin, chunk_end) over chunks of [begin, end) taken dynamically by torch's threads:
// chunks of at least `grain` items, about 8 per thread, so that the faster thread takes more.
// For bodies whose chunks are independent (rows of a GEMM, elements of an update).
template <class F>
void parallel_chunks(int64_t begin, int64_t end, int64_t grain, const F& f) {
  if (begin >= end) return;
  const int64_t total = end - begin;
  const int64_t threads = std::max(1, at::get_num_threads());
  if (threads <= 1 || at::in_parallel_region() || total <= grain) {
    f(begin, end);
    return;
  }
  constexpr int64_t kChunksPerThread = 8;
  const int64_t chunk =
      std::max<int64_t>(std::max<int64_t>(grain, 1),
                        (total + kChunksPerThread * threads - 1) / (kChunksPerThread * threads));
  const int64_t chunks = (total + chunk - 1) / chunk;
  parallel_dynamic(chunks, [&](WorkQueue& queue) {
    for (int64_t c; queue.take(c);) {
      const int64_t b = begin + c * chunk;
      f(b, std::min(end, b + chunk));
    }
  });
}

}  // namespace jp::models
