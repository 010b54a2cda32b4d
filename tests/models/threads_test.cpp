// BLAS detection and thread control in a process that links LibTorch.
#include "jp/core/threads.h"

#include <dlfcn.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "jp/core/check.h"
#include "jp/models/parallel.h"
#include "jp/models/threads.h"

namespace jp {
namespace {

TEST(ThreadsTest, DetectsTheBlasThatServesSgemm) {
  // Make sure torch has been used (the BLAS is a load-time dependency of libtorch_cpu anyway).
  auto a = torch::ones({8, 8});
  EXPECT_EQ(a.mm(a)[0][0].item<float>(), 8.f);
  const BlasInfo info = detect_blas();
  ASSERT_NE(info.backend, BlasBackend::kNone) << "libtorch without a BLAS?";
  EXPECT_FALSE(info.library.empty());
  std::printf("BLAS: %s (%s) %s\n", to_string(info.backend), info.library.c_str(),
              info.config.c_str());
  if (info.backend == BlasBackend::kOpenBlas) {
    EXPECT_FALSE(info.config.empty());
    EXPECT_FALSE(warn_if_reference_blas());
  }
  EXPECT_EQ(warn_if_reference_blas(), info.backend == BlasBackend::kReference);
}

// torch's pool gets the threads, OpenBLAS's stays at one (its spinning workers next to torch's
// made two threads slower than one).
TEST(ThreadsTest, SetNumThreadsSetsTorchAndOpenBlas) {
  const BlasInfo info = detect_blas();
  using GetFn = int (*)();
  auto get = reinterpret_cast<GetFn>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  if (info.backend == BlasBackend::kOpenBlas && get != nullptr) {
    ASSERT_TRUE(set_blas_num_threads(2));
    EXPECT_EQ(get(), 2);
  }
  models::set_num_threads(2);
  EXPECT_EQ(at::get_num_threads(), 2);
  EXPECT_EQ(at::get_num_interop_threads(), 1);
  if (info.backend == BlasBackend::kOpenBlas && get != nullptr) {
    EXPECT_EQ(get(), 1);
  }
  models::set_num_threads(1);
  EXPECT_EQ(at::get_num_threads(), 1);
  if (info.backend == BlasBackend::kOpenBlas && get != nullptr) {
    EXPECT_EQ(get(), 1);
  }
  EXPECT_EQ(set_blas_num_threads(1), info.backend == BlasBackend::kOpenBlas);
  EXPECT_THROW(models::set_num_threads(0), ContractError);
}

// Our kernels split their work with jp::models::parallel_for. It must really run on several
// threads (the library is compiled with OpenMP: at::parallel_for is a header template that is
// serial without it), with the caller's thread-local state on every thread.
TEST(ParallelForTest, SplitsOverTorchsThreadsWithTheCallersState) {
  models::set_num_threads(2);
  std::mutex mutex;
  std::set<std::thread::id> ids;
  std::vector<int> inference(2, -1), grad(2, -1);
  auto out = torch::zeros({2});  // an inference tensor only inside the guard below
  {
    c10::InferenceMode guard;
    auto target = torch::zeros({2});
    ASSERT_TRUE(target.is_inference());
    models::parallel_for(0, 2, 1, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) {
        inference[i] = c10::InferenceMode::is_enabled() ? 1 : 0;
        grad[i] = torch::GradMode::is_enabled() ? 1 : 0;
        // An in-place ATen op on an inference tensor: an error outside InferenceMode.
        target.narrow(0, i, 1).fill_(static_cast<float>(i + 1));
      }
      std::lock_guard<std::mutex> lock(mutex);
      ids.insert(std::this_thread::get_id());
    });
    out.copy_(target);
  }
  EXPECT_EQ(ids.size(), 2u) << "parallel_for ran on one thread: is the code built with OpenMP?";
  EXPECT_EQ(inference, (std::vector<int>{1, 1}));
  EXPECT_EQ(grad, (std::vector<int>{0, 0}));
  EXPECT_EQ(out[0].item<float>(), 1.f);
  EXPECT_EQ(out[1].item<float>(), 2.f);

  // Grad mode off in the caller is off in the workers (no autograd graph from their ATen ops).
  {
    torch::NoGradGuard no_grad;
    std::vector<int> seen(2, -1);
    models::parallel_for(0, 2, 1, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) seen[i] = torch::GradMode::is_enabled() ? 1 : 0;
    });
    EXPECT_EQ(seen, (std::vector<int>{0, 0}));
  }
  // An exception on a worker reaches the caller.
  EXPECT_THROW(models::parallel_for(0, 2, 1,
                                    [&](int64_t begin, int64_t) {
                                      if (begin == 1) throw std::runtime_error("worker");
                                    }),
               std::runtime_error);
  // One thread: the caller runs the whole range as one chunk.
  models::set_num_threads(1);
  std::vector<std::pair<int64_t, int64_t>> chunks;
  models::parallel_for(0, 10, 1,
                       [&](int64_t begin, int64_t end) { chunks.emplace_back(begin, end); });
  EXPECT_EQ(chunks, (std::vector<std::pair<int64_t, int64_t>>{{0, 10}}));
}

// parallel_dynamic: every item taken exactly once, at any thread count; parallel_chunks: the
// chunks tile the range, each at least `grain` long but the last.
TEST(ParallelForTest, DynamicTakesEveryItemOnceAndChunksTileTheRange) {
  for (const int threads : {1, 2}) {
    models::set_num_threads(threads);
    for (const int64_t n : {1, 2, 7, 64, 1000}) {
      std::vector<std::atomic<int>> seen(static_cast<size_t>(n));
      models::parallel_dynamic(n, [&](models::WorkQueue& queue) {
        for (int64_t i; queue.take(i);) seen[static_cast<size_t>(i)].fetch_add(1);
      });
      for (int64_t i = 0; i < n; ++i) EXPECT_EQ(seen[static_cast<size_t>(i)].load(), 1) << n;

      for (const int64_t grain : {1, 3, 100}) {
        std::mutex mutex;
        std::vector<std::pair<int64_t, int64_t>> chunks;
        models::parallel_chunks(5, 5 + n, grain, [&](int64_t begin, int64_t end) {
          std::lock_guard<std::mutex> lock(mutex);
          chunks.emplace_back(begin, end);
        });
        std::sort(chunks.begin(), chunks.end());
        ASSERT_FALSE(chunks.empty());
        EXPECT_EQ(chunks.front().first, 5);
        EXPECT_EQ(chunks.back().second, 5 + n);
        for (size_t c = 0; c < chunks.size(); ++c) {
          EXPECT_LT(chunks[c].first, chunks[c].second);
          if (c + 1 < chunks.size()) {
            EXPECT_EQ(chunks[c].second, chunks[c + 1].first);
            EXPECT_GE(chunks[c].second - chunks[c].first, grain);
          }
        }
      }
    }
  }
  models::set_num_threads(1);
}

// Work sharing: a thread held up on one item does not hold up the rest. The thread that takes
// item 0 blocks on it until the other thread has done every other item (with a static split in
// halves the other thread could do only its half, and this would time out).
TEST(ParallelForTest, DynamicLetsTheOtherThreadTakeTheRestWhileOneIsHeldUp) {
  models::set_num_threads(2);
  constexpr int64_t kItems = 40;
  std::mutex mutex;
  std::condition_variable done;
  int64_t others_done = 0;
  bool timed_out = false;
  std::thread::id holder;
  std::set<std::thread::id> others;
  models::parallel_dynamic(kItems, [&](models::WorkQueue& queue) {
    for (int64_t i; queue.take(i);) {
      std::unique_lock<std::mutex> lock(mutex);
      if (i == 0) {
        holder = std::this_thread::get_id();
        timed_out = !done.wait_for(lock, std::chrono::seconds(20),
                                   [&] { return others_done == kItems - 1; });
      } else {
        ++others_done;
        others.insert(std::this_thread::get_id());
        done.notify_all();
      }
    }
  });
  models::set_num_threads(1);
  EXPECT_FALSE(timed_out) << "the other thread did " << others_done << " of " << kItems - 1;
  EXPECT_EQ(others_done, kItems - 1);
  EXPECT_EQ(others.count(holder), 0u) << "the held-up thread did other items";
}

}  // namespace
}  // namespace jp
