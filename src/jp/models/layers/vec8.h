// Private to the CPU row kernels (sft_kernels.cpp, conv1d_kernels.cpp): an 8-float GCC vector and
// its helpers, and the multi-versioning attribute. Include only from kernel sources.
#pragma once

#include <cmath>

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

// LayerNorm statistics of the row x[0, nv * 8): two passes, like the variance torch uses.
JP_INLINE void moments(const float* x, int nv, float inv_dim, float eps, float* mean,
                       float* rstd) {
  Vec s0 = {}, s1 = {};
  int k = 0;
  for (; k + 1 < nv; k += 2) {
    s0 += load(x + k * kLanes);
    s1 += load(x + (k + 1) * kLanes);
  }
  if (k < nv) s0 += load(x + k * kLanes);
  const float m = hsum(s0 + s1) * inv_dim;
  const Vec mv = splat(m);
  Vec q0 = {}, q1 = {};
  for (k = 0; k + 1 < nv; k += 2) {
    const Vec c0 = load(x + k * kLanes) - mv;
    const Vec c1 = load(x + (k + 1) * kLanes) - mv;
    q0 += c0 * c0;
    q1 += c1 * c1;
  }
  if (k < nv) {
    const Vec c = load(x + k * kLanes) - mv;
    q0 += c * c;
  }
  *mean = m;
  *rstd = 1.f / std::sqrt(hsum(q0 + q1) * inv_dim + eps);
}

typedef int Ivec __attribute__((vector_size(32)));

// exp(x) for x <= 0 on 8 lanes: x = n ln2 + r with |r| <= ln2 / 2, exp(r) by a degree-6
// polynomial (relative error ~1e-7), 2^n from the exponent bits. Inputs below -87 give exp(-87).
JP_INLINE Vec exp_nonpositive(Vec x) {
  x = x < -87.f ? splat(-87.f) : x;
  const Vec magic = splat(12582912.f);  // 1.5 * 2^23: adding it rounds to an integer
  const Vec t = x * 1.44269504f + magic;
  const Vec n = t - magic;
  const Vec r = (x - n * 0.693359375f) - n * -2.12194440e-4f;
  Vec y = splat(1.9875691500e-4f);
  y = y * r + 1.3981999507e-3f;
  y = y * r + 8.3334519073e-3f;
  y = y * r + 4.1665795894e-2f;
  y = y * r + 1.6666665459e-1f;
  y = y * r + 5.0000001201e-1f;
  y = y * (r * r) + r + 1.f;
  const Ivec bits = (__builtin_convertvector(n, Ivec) + 127) << 23;
  Vec scale;
  __builtin_memcpy(&scale, &bits, sizeof scale);
  return y * scale;
}

// The dot products of the eight rows qk[h, :] (h < 8, rows `dim` apart) with x, one lane per h
// (V > 0: a compile-time count of 8-float blocks, else nv).
template <int V>
JP_INLINE Vec head_scores(const float* qk, const float* x, int nv, int64_t dim) {
  Vec acc[kLanes] = {};
  for (int k = 0; k < (V > 0 ? V : nv); ++k) {
    const Vec xv = load(x + k * kLanes);
    for (int h = 0; h < kLanes; ++h) acc[h] += load(qk + h * dim + k * kLanes) * xv;
  }
  Vec s;
  for (int h = 0; h < kLanes; ++h) s[h] = hsum(acc[h]);
  return s;
}

}  // namespace jp::models::kernels::vec8
