#include "jp/models/layers/sft_kernels.h"

#include <cmath>

#include "jp/core/check.h"

// Multi-versioned for the vector widths of current x86 CPUs (runtime dispatch by the loader);
// the row helpers are always_inline so that each clone compiles them for its own ISA.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define JP_KERNEL_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define JP_KERNEL_CLONES
#endif
#define JP_INLINE __attribute__((always_inline)) inline

namespace jp::models::kernels {

namespace {

// 16 floats; GCC lowers it to one zmm (AVX-512), two ymm (AVX2) or four xmm registers.
typedef float Vec __attribute__((vector_size(64)));
typedef float Vec8 __attribute__((vector_size(32)));
typedef float Vec4 __attribute__((vector_size(16)));
constexpr int kLanes = 16;
constexpr int kMaxVecs = 64;  // D <= 1024

JP_INLINE Vec load(const float* p) {
  Vec v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
JP_INLINE void store(float* p, Vec v) { __builtin_memcpy(p, &v, sizeof v); }
JP_INLINE Vec splat(float x) { return Vec{} + x; }
JP_INLINE Vec relu(Vec v) { return v > 0.f ? v : Vec{}; }
JP_INLINE float hsum(Vec v) {
  const Vec8 a = __builtin_shufflevector(v, v, 0, 1, 2, 3, 4, 5, 6, 7) +
                 __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15);
  const Vec4 b = __builtin_shufflevector(a, a, 0, 1, 2, 3) + __builtin_shufflevector(a, a, 4, 5, 6, 7);
  return (b[0] + b[2]) + (b[1] + b[3]);
}

// LayerNorm statistics of nv vectors (two-pass, like the variance torch uses).
JP_INLINE void moments(const Vec* x, int nv, float inv_dim, float eps, float* mean, float* rstd) {
  Vec s0 = {}, s1 = {};
  for (int k = 0; k + 1 < nv; k += 2) {
    s0 += x[k];
    s1 += x[k + 1];
  }
  if (nv & 1) s0 += x[nv - 1];
  const float m = hsum(s0 + s1) * inv_dim;
  const Vec mv = splat(m);
  Vec q0 = {}, q1 = {};
  for (int k = 0; k + 1 < nv; k += 2) {
    const Vec c0 = x[k] - mv;
    const Vec c1 = x[k + 1] - mv;
    q0 += c0 * c0;
    q1 += c1 * c1;
  }
  if (nv & 1) {
    const Vec c = x[nv - 1] - mv;
    q0 += c * c;
  }
  *mean = m;
  *rstd = 1.f / std::sqrt(hsum(q0 + q1) * inv_dim + eps);
}

// V > 0: compile-time vector count (fully unrolled, registers); V == 0: runtime count.
template <int V>
JP_INLINE void memory_rows_impl(float* p, const float* recv, const float* send, const float* gamma,
                                const float* beta, int64_t rows, int64_t senders, int64_t dim,
                                float eps) {
  const int nv = V > 0 ? V : static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  Vec x[V > 0 ? V : kMaxVecs];
  for (int64_t r = 0; r < rows; ++r) {
    Vec rv[V > 0 ? V : kMaxVecs];
    for (int k = 0; k < nv; ++k) rv[k] = load(recv + r * dim + k * kLanes);
    for (int64_t i = 0; i < senders; ++i) {
      float* row = p + (r * senders + i) * dim;
      const float* sv = send + i * dim;
      for (int k = 0; k < nv; ++k) x[k] = load(row + k * kLanes) + rv[k] + load(sv + k * kLanes);
      float mean, rstd;
      moments(x, nv, inv_dim, eps, &mean, &rstd);
      const Vec mv = splat(mean), sv_rstd = splat(rstd);
      for (int k = 0; k < nv; ++k) {
        const Vec g = load(gamma + k * kLanes) * sv_rstd;
        store(row + k * kLanes, relu((x[k] - mv) * g + load(beta + k * kLanes)));
      }
    }
  }
}

template <int V>
JP_INLINE void edge_update_rows_impl(const float* g, const float* bias, const float* g_gamma,
                                     const float* g_beta, float* e, const float* e_gamma,
                                     const float* e_beta, int64_t rows, int64_t dim, float eps) {
  const int nv = V > 0 ? V : static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  Vec x[V > 0 ? V : kMaxVecs];
  for (int64_t r = 0; r < rows; ++r) {
    const float* gr = g + r * dim;
    float* er = e + r * dim;
    for (int k = 0; k < nv; ++k) x[k] = load(gr + k * kLanes) + load(bias + k * kLanes);
    float mean, rstd;
    moments(x, nv, inv_dim, eps, &mean, &rstd);
    Vec mv = splat(mean), rv = splat(rstd);
    for (int k = 0; k < nv; ++k) {
      const Vec y = (x[k] - mv) * (load(g_gamma + k * kLanes) * rv) + load(g_beta + k * kLanes);
      x[k] = load(er + k * kLanes) + relu(y);
    }
    moments(x, nv, inv_dim, eps, &mean, &rstd);
    mv = splat(mean);
    rv = splat(rstd);
    for (int k = 0; k < nv; ++k) {
      store(er + k * kLanes,
            (x[k] - mv) * (load(e_gamma + k * kLanes) * rv) + load(e_beta + k * kLanes));
    }
  }
}

template <int V>
JP_INLINE void rpe_embed_rows_impl(const float* rpe, const float* weight_t, const float* bias,
                                   const float* gamma, const float* beta, float* e, int64_t rows,
                                   int64_t channels, int64_t dim, float eps) {
  const int nv = V > 0 ? V : static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  Vec x[V > 0 ? V : kMaxVecs];
  for (int64_t r = 0; r < rows; ++r) {
    const float* in = rpe + r * channels;
    for (int k = 0; k < nv; ++k) x[k] = load(bias + k * kLanes);
    for (int64_t c = 0; c < channels; ++c) {
      const Vec v = splat(in[c]);
      const float* w = weight_t + c * dim;
      for (int k = 0; k < nv; ++k) x[k] += v * load(w + k * kLanes);
    }
    float mean, rstd;
    moments(x, nv, inv_dim, eps, &mean, &rstd);
    const Vec mv = splat(mean), rv = splat(rstd);
    float* out = e + r * dim;
    for (int k = 0; k < nv; ++k) {
      store(out + k * kLanes,
            relu((x[k] - mv) * (load(gamma + k * kLanes) * rv) + load(beta + k * kLanes)));
    }
  }
}

void check_dim(int64_t dim) {
  JP_CHECK(dim > 0 && dim % kLanes == 0 && dim <= kLanes * kMaxVecs,
           "SFT kernels need D % 16 == 0 and D <= 1024, got ", dim);
}

}  // namespace

JP_KERNEL_CLONES
void memory_rows(float* p, const float* recv, const float* send, const float* gamma,
                 const float* beta, int64_t rows, int64_t senders, int64_t dim, float eps) {
  check_dim(dim);
  if (dim == 128) {
    memory_rows_impl<8>(p, recv, send, gamma, beta, rows, senders, dim, eps);
  } else {
    memory_rows_impl<0>(p, recv, send, gamma, beta, rows, senders, dim, eps);
  }
}

JP_KERNEL_CLONES
void edge_update_rows(const float* g, const float* bias, const float* g_gamma, const float* g_beta,
                      float* e, const float* e_gamma, const float* e_beta, int64_t rows,
                      int64_t dim, float eps) {
  check_dim(dim);
  if (dim == 128) {
    edge_update_rows_impl<8>(g, bias, g_gamma, g_beta, e, e_gamma, e_beta, rows, dim, eps);
  } else {
    edge_update_rows_impl<0>(g, bias, g_gamma, g_beta, e, e_gamma, e_beta, rows, dim, eps);
  }
}

JP_KERNEL_CLONES
void rpe_embed_rows(const float* rpe, const float* weight_t, const float* bias, const float* gamma,
                    const float* beta, float* e, int64_t rows, int64_t channels, int64_t dim,
                    float eps) {
  check_dim(dim);
  if (dim == 128) {
    rpe_embed_rows_impl<8>(rpe, weight_t, bias, gamma, beta, e, rows, channels, dim, eps);
  } else {
    rpe_embed_rows_impl<0>(rpe, weight_t, bias, gamma, beta, e, rows, channels, dim, eps);
  }
}

}  // namespace jp::models::kernels
