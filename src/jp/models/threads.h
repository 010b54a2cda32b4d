// Thread settings for LibTorch work (the future `--threads N`).
#pragma once

namespace jp::models {

// Sets torch's intra-op threads (at::set_num_threads, which also sets OpenMP's) and OpenBLAS's
// own pool to `threads` together, and torch's inter-op pool to 1 (only possible before the first
// inter-op work; later calls leave it). Warns once when the reference BLAS is active. The first
// call also applies jp::tune_malloc_for_tensors (glibc malloc settings, core/malloc_tuning.h) and
// runs one small priming GEMM (see threads.cpp: OpenBLAS's start-up state).
void set_num_threads(int threads);

}  // namespace jp::models
