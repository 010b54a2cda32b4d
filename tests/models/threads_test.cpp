// BLAS detection and thread control in a process that links LibTorch.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "jp/core/check.h"
#include "jp/core/threads.h"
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

}  // namespace
}  // namespace jp
