// BLAS detection and thread control in a process that links LibTorch.
#include "jp/core/threads.h"

#include <dlfcn.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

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

// parallel_strided deals the items round-robin: every item once, item i on worker i % W.
TEST(ParallelForTest, StridedDealsEveryItemOnceRoundRobin) {
  for (const int threads : {1, 2}) {
    models::set_num_threads(threads);
    for (const int64_t n : {1, 2, 7, 64}) {
      std::vector<int> seen(static_cast<size_t>(n), 0);
      std::vector<int64_t> worker(static_cast<size_t>(n), -1);
      int64_t stride_seen = 0;
      std::mutex mutex;
      models::parallel_strided(n, [&](int64_t first, int64_t stride) {
        for (int64_t i = first; i < n; i += stride) {
          ++seen[static_cast<size_t>(i)];
          worker[static_cast<size_t>(i)] = first;
        }
        std::lock_guard<std::mutex> lock(mutex);
        stride_seen = stride;
      });
      const int64_t workers = std::min<int64_t>(threads, n);
      EXPECT_EQ(stride_seen, workers) << n;
      for (int64_t i = 0; i < n; ++i) {
        EXPECT_EQ(seen[static_cast<size_t>(i)], 1) << n << " " << i;
        EXPECT_EQ(worker[static_cast<size_t>(i)], i % workers) << n << " " << i;
      }
    }
  }
  models::set_num_threads(1);
}

}  // namespace
}  // namespace jp
