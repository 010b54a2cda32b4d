// glibc malloc settings for tensor workloads (BENCHMARKS.md, SIMPL forward, "Session 7": glibc
// malloc). Torch-free.
#pragma once

#include <functional>

namespace jp {

// glibc's defaults serve every allocation above a threshold that adapts between 128 KB and 32 MB
// with fresh mmap pages, and give the heap top back to the OS above twice that threshold. Tensor
// code that frees and reallocates buffers of many megabytes every step (a training step, the ATen
// modules' forward) then page-faults on every step: a training step at 16 actors / 64 lanes ran
// 2.1x to 2.2x slower, at 64 / 256 2.4x to 2.5x slower, than with the settings below.
constexpr long kMallocMmapThreshold = 256L << 20;  // M_MMAP_THRESHOLD: 256 MB
constexpr long kMallocTrimThreshold = 512L << 20;  // M_TRIM_THRESHOLD: 512 MB

// Whether the settings are wanted, given the environment (`getenv`): not when the user set glibc's
// own malloc variables (MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_, MALLOC_TOP_PAD_,
// MALLOC_MMAP_MAX_, or glibc.malloc tunables in GLIBC_TUNABLES), nor with JP_MALLOC_TUNING=0.
bool malloc_tuning_wanted(const std::function<const char*(const char*)>& getenv);

// Applies kMallocMmapThreshold and kMallocTrimThreshold with mallopt once per process, when
// malloc_tuning_wanted (the real environment) and the C library is glibc. The cost: freed memory
// below 512 MB at the heap top stays with the process (peak RSS of the 64 / 256 training step:
// 1.4 -> 2.1 GB). Returns whether the settings are in force. jp::models::set_num_threads calls it.
bool tune_malloc_for_tensors();

}  // namespace jp
