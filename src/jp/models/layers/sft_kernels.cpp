#include "jp/models/layers/sft_kernels.h"

#include <cmath>
#include <vector>

#include "jp/core/check.h"
#include "jp/models/layers/vec8.h"

namespace jp::models::kernels {

namespace {

using namespace vec8;
constexpr int64_t kMaxDim = 1024;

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

// out = act((x - mean) * rstd * gamma + beta); x may be out.
template <bool Relu>
JP_INLINE void normalize(const float* x, float mean, float rstd, const float* gamma,
                         const float* beta, float* out, int nv) {
  const Vec mv = splat(mean), rv = splat(rstd);
  for (int k = 0; k < nv; ++k) {
    Vec y = (load(x + k * kLanes) - mv) * (load(gamma + k * kLanes) * rv) +
            load(beta + k * kLanes);
    if (Relu) y = relu(y);
    store(out + k * kLanes, y);
  }
}

// Sum and centred sum of squares of two rows at once: the two rows' dependency chains interleave,
// which hides the add latency that bounds a single row (same two-pass arithmetic as moments()).
JP_INLINE void moments2(const float* a, const float* b, int nv, float inv_dim, float eps,
                        float* mean_a, float* rstd_a, float* mean_b, float* rstd_b) {
  Vec sa0 = {}, sa1 = {}, sb0 = {}, sb1 = {};
  int k = 0;
  for (; k + 1 < nv; k += 2) {
    sa0 += load(a + k * kLanes);
    sb0 += load(b + k * kLanes);
    sa1 += load(a + (k + 1) * kLanes);
    sb1 += load(b + (k + 1) * kLanes);
  }
  if (k < nv) {
    sa0 += load(a + k * kLanes);
    sb0 += load(b + k * kLanes);
  }
  const float ma = hsum(sa0 + sa1) * inv_dim;
  const float mb = hsum(sb0 + sb1) * inv_dim;
  const Vec mva = splat(ma), mvb = splat(mb);
  Vec qa0 = {}, qa1 = {}, qb0 = {}, qb1 = {};
  for (k = 0; k + 1 < nv; k += 2) {
    const Vec ca0 = load(a + k * kLanes) - mva;
    const Vec cb0 = load(b + k * kLanes) - mvb;
    const Vec ca1 = load(a + (k + 1) * kLanes) - mva;
    const Vec cb1 = load(b + (k + 1) * kLanes) - mvb;
    qa0 += ca0 * ca0;
    qb0 += cb0 * cb0;
    qa1 += ca1 * ca1;
    qb1 += cb1 * cb1;
  }
  if (k < nv) {
    const Vec ca = load(a + k * kLanes) - mva;
    const Vec cb = load(b + k * kLanes) - mvb;
    qa0 += ca * ca;
    qb0 += cb * cb;
  }
  *mean_a = ma;
  *mean_b = mb;
  *rstd_a = 1.f / std::sqrt(hsum(qa0 + qa1) * inv_dim + eps);
  *rstd_b = 1.f / std::sqrt(hsum(qb0 + qb1) * inv_dim + eps);
}

// V > 0: compile-time vector count (the loops unroll fully); V == 0: runtime count.
template <int V>
JP_INLINE void memory_rows_impl(float* p, const float* recv, const float* send, const float* gamma,
                                const float* beta, int64_t rows, int64_t senders, int64_t dim,
                                float eps) {
  const int nv = V > 0 ? V : static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  for (int64_t r = 0; r < rows; ++r) {
    const float* rv = recv + r * dim;
    int64_t i = 0;
    for (; i + 1 < senders; i += 2) {
      float* a = p + (r * senders + i) * dim;
      float* b = a + dim;
      const float* sa = send + i * dim;
      const float* sb = sa + dim;
      for (int k = 0; k < nv; ++k) {
        const Vec rk = load(rv + k * kLanes);
        store(a + k * kLanes, load(a + k * kLanes) + rk + load(sa + k * kLanes));
        store(b + k * kLanes, load(b + k * kLanes) + rk + load(sb + k * kLanes));
      }
      float mean_a, rstd_a, mean_b, rstd_b;
      moments2(a, b, nv, inv_dim, eps, &mean_a, &rstd_a, &mean_b, &rstd_b);
      normalize<true>(a, mean_a, rstd_a, gamma, beta, a, nv);
      normalize<true>(b, mean_b, rstd_b, gamma, beta, b, nv);
    }
    for (; i < senders; ++i) {
      float* row = p + (r * senders + i) * dim;
      const float* sv = send + i * dim;
      for (int k = 0; k < nv; ++k) {
        store(row + k * kLanes,
              load(row + k * kLanes) + load(rv + k * kLanes) + load(sv + k * kLanes));
      }
      float mean, rstd;
      moments(row, nv, inv_dim, eps, &mean, &rstd);
      normalize<true>(row, mean, rstd, gamma, beta, row, nv);
    }
  }
}

// x (= g + bias, with LN statistics mean, rstd) becomes e + relu(LN_g(x)), in place.
JP_INLINE void edge_residual(const float* g_gamma, const float* g_beta, const float* e,
                             float mean, float rstd, float* x, int nv) {
  const Vec mv = splat(mean), rv = splat(rstd);
  for (int k = 0; k < nv; ++k) {
    const Vec y = (load(x + k * kLanes) - mv) * (load(g_gamma + k * kLanes) * rv) +
                  load(g_beta + k * kLanes);
    store(x + k * kLanes, load(e + k * kLanes) + relu(y));
  }
}

template <int V>
JP_INLINE void edge_update_rows_impl(const float* g, const float* bias, const float* g_gamma,
                                     const float* g_beta, float* e, const float* e_gamma,
                                     const float* e_beta, int64_t rows, int64_t dim, float eps) {
  const int nv = V > 0 ? V : static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  alignas(64) float xa[kMaxDim];
  alignas(64) float xb[kMaxDim];
  int64_t r = 0;
  for (; r + 1 < rows; r += 2) {
    const float* ga = g + r * dim;
    const float* gb = ga + dim;
    float* ea = e + r * dim;
    float* eb = ea + dim;
    for (int k = 0; k < nv; ++k) {
      const Vec bk = load(bias + k * kLanes);
      store(xa + k * kLanes, load(ga + k * kLanes) + bk);
      store(xb + k * kLanes, load(gb + k * kLanes) + bk);
    }
    float ma, ra, mb, rb;
    moments2(xa, xb, nv, inv_dim, eps, &ma, &ra, &mb, &rb);
    edge_residual(g_gamma, g_beta, ea, ma, ra, xa, nv);
    edge_residual(g_gamma, g_beta, eb, mb, rb, xb, nv);
    moments2(xa, xb, nv, inv_dim, eps, &ma, &ra, &mb, &rb);
    normalize<false>(xa, ma, ra, e_gamma, e_beta, ea, nv);
    normalize<false>(xb, mb, rb, e_gamma, e_beta, eb, nv);
  }
  for (; r < rows; ++r) {
    const float* gr = g + r * dim;
    float* er = e + r * dim;
    for (int k = 0; k < nv; ++k) {
      store(xa + k * kLanes, load(gr + k * kLanes) + load(bias + k * kLanes));
    }
    float mean, rstd;
    moments(xa, nv, inv_dim, eps, &mean, &rstd);
    edge_residual(g_gamma, g_beta, er, mean, rstd, xa, nv);
    moments(xa, nv, inv_dim, eps, &mean, &rstd);
    normalize<false>(xa, mean, rstd, e_gamma, e_beta, er, nv);
  }
}

template <int V>
JP_INLINE void rpe_embed_rows_impl(const float* rpe, const float* weight_t, const float* bias,
                                   const float* gamma, const float* beta, float* e, int64_t rows,
                                   int64_t channels, int64_t dim, float eps) {
  const int nv = V > 0 ? V : static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  for (int64_t r = 0; r < rows; ++r) {
    const float* in = rpe + r * channels;
    float* out = e + r * dim;
    for (int k = 0; k < nv; ++k) {
      Vec x = load(bias + k * kLanes);
      for (int64_t c = 0; c < channels; ++c) {
        x += splat(in[c]) * load(weight_t + c * dim + k * kLanes);
      }
      store(out + k * kLanes, x);
    }
    float mean, rstd;
    moments(out, nv, inv_dim, eps, &mean, &rstd);
    normalize<true>(out, mean, rstd, gamma, beta, out, nv);
  }
}

void check_dim(int64_t dim) {
  JP_CHECK(dim > 0 && dim % 16 == 0 && dim <= kMaxDim,
           "SFT kernels need D % 16 == 0 and D <= 1024, got ", dim);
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

static_assert(kAttentionHeads == kLanes, "the head scores of one memory row are one vector");

// The eight head scores qk[h, :] . x of one memory row, as one vector.
template <int V>
JP_INLINE Vec head_scores(const float* qk, const float* x, int nv, int64_t dim) {
  Vec acc[kAttentionHeads] = {};
  for (int k = 0; k < (V > 0 ? V : nv); ++k) {
    const Vec xv = load(x + k * kLanes);
    for (int h = 0; h < kAttentionHeads; ++h) acc[h] += load(qk + h * dim + k * kLanes) * xv;
  }
  Vec s;
  for (int h = 0; h < kAttentionHeads; ++h) s[h] = hsum(acc[h]);
  return s;
}

// Per receiver, three passes over its memory rows: the head scores of every sender (and their
// maximum), the softmax weights, then the weighted sums one 8-float column block at a time with
// the eight head accumulators in registers. The weights of all senders are known before the sums,
// so nothing is rescaled and the accumulators are stored once, not once per sender.
template <int V>
JP_INLINE void attention_rows_impl(const float* p, const float* qk, float* agg, int64_t rows,
                                   int64_t senders, int64_t dim, float* weights) {
  const int nv = V > 0 ? V : static_cast<int>(dim / kLanes);
  for (int64_t r = 0; r < rows; ++r) {
    const float* pr = p + r * senders * dim;
    const float* q = qk + r * kAttentionHeads * dim;
    float* out = agg + r * kAttentionHeads * dim;
    Vec m = head_scores<V>(q, pr, nv, dim);
    store(weights, m);
    for (int64_t i = 1; i < senders; ++i) {
      const Vec s = head_scores<V>(q, pr + i * dim, nv, dim);
      store(weights + i * kAttentionHeads, s);
      m = s > m ? s : m;
    }
    Vec l = {};
    for (int64_t i = 0; i < senders; ++i) {
      const Vec w = exp_nonpositive(load(weights + i * kAttentionHeads) - m);
      store(weights + i * kAttentionHeads, w);
      l += w;
    }
    const Vec inv = 1.f / l;
    for (int k = 0; k < nv; ++k) {
      Vec a[kAttentionHeads] = {};
      const float* x = pr + k * kLanes;
      for (int64_t i = 0; i < senders; ++i) {
        const Vec xv = load(x + i * dim);
        const float* w = weights + i * kAttentionHeads;
        for (int h = 0; h < kAttentionHeads; ++h) a[h] += splat(w[h]) * xv;
      }
      for (int h = 0; h < kAttentionHeads; ++h) store(out + h * dim + k * kLanes, a[h] * inv[h]);
    }
  }
}

}  // namespace

JP_KERNEL_CLONES
void memory_rows(float* p, const float* recv, const float* send, const float* gamma,
                 const float* beta, int64_t rows, int64_t senders, int64_t dim, float eps) {
  check_dim(dim);
  if (dim == 128) {
    memory_rows_impl<16>(p, recv, send, gamma, beta, rows, senders, dim, eps);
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
    edge_update_rows_impl<16>(g, bias, g_gamma, g_beta, e, e_gamma, e_beta, rows, dim, eps);
  } else {
    edge_update_rows_impl<0>(g, bias, g_gamma, g_beta, e, e_gamma, e_beta, rows, dim, eps);
  }
}

JP_KERNEL_CLONES
void attention_rows(const float* p, const float* qk, float* agg, int64_t rows, int64_t senders,
                    int64_t dim) {
  check_dim(dim);
  JP_CHECK(senders >= 1, "attention_rows: no senders");
  // The softmax weights of one receiver: senders x 8 floats, reused across calls of a thread.
  thread_local std::vector<float> weights;
  if (static_cast<int64_t>(weights.size()) < senders * kAttentionHeads) {
    weights.resize(static_cast<size_t>(senders * kAttentionHeads));
  }
  if (dim == 128) {
    attention_rows_impl<16>(p, qk, agg, rows, senders, dim, weights.data());
  } else {
    attention_rows_impl<0>(p, qk, agg, rows, senders, dim, weights.data());
  }
}

JP_KERNEL_CLONES
void rpe_embed_rows(const float* rpe, const float* weight_t, const float* bias, const float* gamma,
                    const float* beta, float* e, int64_t rows, int64_t channels, int64_t dim,
                    float eps) {
  check_dim(dim);
  if (dim == 128) {
    rpe_embed_rows_impl<16>(rpe, weight_t, bias, gamma, beta, e, rows, channels, dim, eps);
  } else {
    rpe_embed_rows_impl<0>(rpe, weight_t, bias, gamma, beta, e, rows, channels, dim, eps);
  }
}

}  // namespace jp::models::kernels
