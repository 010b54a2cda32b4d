// Thread settings for LibTorch work (the future `--threads N`).
#pragma once

namespace jp::models {

// Sets torch's intra-op threads (at::set_num_threads, which also sets OpenMP's) to `threads`,
// OpenBLAS's own pool to 1 with it (the parallel work runs on torch's pool; two spinning pools
// made two threads slower than one, threads.cpp), and torch's inter-op pool to 1 (only possible
// before the first inter-op work; later calls leave it). Warns once when the reference BLAS is
// active. The first call also applies jp::tune_malloc_for_tensors (glibc malloc settings,
// core/malloc_tuning.h) and runs one small priming GEMM (see threads.cpp: OpenBLAS's start-up
// state).
void set_num_threads(int threads);

// The thread-count rule of every command (`--threads N`, `run.threads`): N >= 1 is N; 0 is every
// core of the machine, asked for explicitly. The default everywhere is 1: torch's OpenMP and
// OpenBLAS spin-wait at their barriers, so two threads on a 2-core machine that is busy with
// anything else collapsed an epoch from 2.8 s to 26.8 s, while one thread cannot oversubscribe.
inline constexpr int kDefaultThreads = 1;
int resolve_threads(int requested);

}  // namespace jp::models
