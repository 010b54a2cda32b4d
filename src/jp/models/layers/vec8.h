// Private to the CPU row kernels (sft_kernels.cpp, conv1d_kernels.cpp): an 8-float GCC vector and
// its helpers, and the multi-versioning attribute. Include only from kernel sources.
#pragma once

// Multi-versioned for the vector widths of current x86 CPUs (runtime dispatch by the loader);
// the helpers are always_inline so that each clone compiles them for its own ISA.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define JP_KERNEL_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define JP_KERNEL_CLONES
#endif
#define JP_INLINE __attribute__((always_inline)) inline

namespace jp::models::kernels::vec8 {

// 8 floats: one ymm register (AVX2 and AVX-512 clones) or two xmm registers (baseline). Rows are
// streamed from L1 pass by pass rather than held in register arrays: a 128-wide row alone would
// take all sixteen ymm registers, and the spills made the kernels several times slower.
typedef float Vec __attribute__((vector_size(32)));
typedef float Vec4 __attribute__((vector_size(16)));
constexpr int kLanes = 8;

JP_INLINE Vec load(const float* p) {
  Vec v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
JP_INLINE void store(float* p, Vec v) { __builtin_memcpy(p, &v, sizeof v); }
JP_INLINE Vec splat(float x) { return Vec{} + x; }
JP_INLINE Vec relu(Vec v) { return v > 0.f ? v : Vec{}; }
JP_INLINE float hsum(Vec v) {
  const Vec4 b =
      __builtin_shufflevector(v, v, 0, 1, 2, 3) + __builtin_shufflevector(v, v, 4, 5, 6, 7);
  return (b[0] + b[2]) + (b[1] + b[3]);
}

}  // namespace jp::models::kernels::vec8
