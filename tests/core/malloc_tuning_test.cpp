// glibc malloc settings for tensor workloads: when they apply, and what they change.
#include "jp/core/malloc_tuning.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <map>
#include <string>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace jp {
namespace {

bool wanted_with(const std::map<std::string, std::string>& env) {
  return malloc_tuning_wanted([&env](const char* name) -> const char* {
    auto it = env.find(name);
    return it == env.end() ? nullptr : it->second.c_str();
  });
}

TEST(MallocTuning, TheUsersOwnMallocSettingsWin) {
  EXPECT_TRUE(wanted_with({}));
  EXPECT_TRUE(wanted_with({{"JP_MALLOC_TUNING", "1"}, {"HOME", "/"}}));
  EXPECT_FALSE(wanted_with({{"JP_MALLOC_TUNING", "0"}}));
  EXPECT_FALSE(wanted_with({{"MALLOC_MMAP_THRESHOLD_", "131072"}}));
  EXPECT_FALSE(wanted_with({{"MALLOC_TRIM_THRESHOLD_", "0"}}));
  EXPECT_FALSE(wanted_with({{"MALLOC_TOP_PAD_", "0"}}));
  EXPECT_FALSE(wanted_with({{"MALLOC_MMAP_MAX_", "0"}}));
  EXPECT_FALSE(wanted_with({{"GLIBC_TUNABLES", "glibc.malloc.trim_threshold=1"}}));
  EXPECT_TRUE(wanted_with({{"GLIBC_TUNABLES", "glibc.cpu.hwcaps=-AVX512F"}}));
}

#if defined(__GLIBC__)
// Bytes of this 64 MB block that glibc mmapped (0 when it came from the heap).
size_t mmapped_bytes_of_a_64mb_block() {
  const size_t before = mallinfo2().hblkhd;
  auto* block = static_cast<char*>(std::malloc(64u << 20));
  EXPECT_NE(block, nullptr);
  std::memset(block, 1, 64u << 20);
  const size_t during = mallinfo2().hblkhd;
  EXPECT_EQ(block[(32u << 20) + 7], 1);
  std::free(block);
  return during - before;
}

TEST(MallocTuning, LargeBlocksComeFromTheHeapAndStayThere) {
  if (!malloc_tuning_wanted([](const char* name) { return std::getenv(name); })) {
    GTEST_SKIP() << "the environment configures glibc malloc";
  }
  // glibc's default: a 64 MB block is above the largest dynamic threshold (32 MB), so mmapped.
  EXPECT_GE(mmapped_bytes_of_a_64mb_block(), size_t{64} << 20);
  ASSERT_TRUE(tune_malloc_for_tensors());
  EXPECT_TRUE(tune_malloc_for_tensors());  // once per process, idempotent
  EXPECT_EQ(mmapped_bytes_of_a_64mb_block(), 0u);
  // The freed block stays in the heap (below the 512 MB trim threshold) for the next step.
  EXPECT_GE(mallinfo2().fordblks, size_t{64} << 20);
}
#endif

}  // namespace
}  // namespace jp
