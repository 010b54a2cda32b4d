#include "jp/models/layers/sft_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "jp/core/check.h"
#include "jp/models/layers/vec8.h"

namespace jp::models::kernels {

namespace {

using namespace vec8;
constexpr int64_t kMaxDim = 1024;

// out = act((x - mean) * rstd * gamma + beta); x may be out.
template <bool Relu>
JP_INLINE void normalize(const float* x, float mean, float rstd, const float* gamma,
                         const float* beta, float* out, int nv) {
  const Vec mv = splat(mean), rv = splat(rstd);
  for (int k = 0; k < nv; ++k) {
    Vec y = (load(x + k * kLanes) - mv) * (load(gamma + k * kLanes) * rv) + load(beta + k * kLanes);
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

// Pair memory rows [t0, t0 + count) of a tile, in place on c (the rows' GEMM result E W_e^T):
// c[t] = relu(LN(c[t] + recv[t / senders] + send[t % senders])). Two rows at a time (moments2).
template <int V>
JP_INLINE void memory_block(float* c, int64_t t0, int64_t count, int64_t senders, const float* recv,
                            const float* send, const float* gamma, const float* beta, int64_t dim,
                            float eps) {
  const int nv = V > 0 ? V : static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  int64_t q = 0;
  for (; q + 1 < count; q += 2) {
    const int64_t ta = t0 + q, tb = ta + 1;
    float* a = c + q * dim;
    float* b = a + dim;
    const float* ra = recv + (ta / senders) * dim;
    const float* sa = send + (ta % senders) * dim;
    const float* rb = recv + (tb / senders) * dim;
    const float* sb = send + (tb % senders) * dim;
    for (int k = 0; k < nv; ++k) {
      store(a + k * kLanes, load(a + k * kLanes) + load(ra + k * kLanes) + load(sa + k * kLanes));
      store(b + k * kLanes, load(b + k * kLanes) + load(rb + k * kLanes) + load(sb + k * kLanes));
    }
    float mean_a, rstd_a, mean_b, rstd_b;
    moments2(a, b, nv, inv_dim, eps, &mean_a, &rstd_a, &mean_b, &rstd_b);
    normalize<true>(a, mean_a, rstd_a, gamma, beta, a, nv);
    normalize<true>(b, mean_b, rstd_b, gamma, beta, b, nv);
  }
  if (q < count) {
    const int64_t t = t0 + q;
    float* row = c + q * dim;
    const float* rv = recv + (t / senders) * dim;
    const float* sv = send + (t % senders) * dim;
    for (int k = 0; k < nv; ++k) {
      store(row + k * kLanes,
            load(row + k * kLanes) + load(rv + k * kLanes) + load(sv + k * kLanes));
    }
    float mean, rstd;
    moments(row, nv, inv_dim, eps, &mean, &rstd);
    normalize<true>(row, mean, rstd, gamma, beta, row, nv);
  }
}

// x (= g + bias, with LN statistics mean, rstd) becomes e + relu(LN_g(x)), in place.
JP_INLINE void edge_residual(const float* g_gamma, const float* g_beta, const float* e, float mean,
                             float rstd, float* x, int nv) {
  const Vec mv = splat(mean), rv = splat(rstd);
  for (int k = 0; k < nv; ++k) {
    const Vec y =
        (load(x + k * kLanes) - mv) * (load(g_gamma + k * kLanes) * rv) + load(g_beta + k * kLanes);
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

static_assert(kAttentionHeads == kLanes, "the head scores of one memory row are one vector");

// Per receiver, three passes over its memory rows: the head scores of every sender (and their
// maximum), the softmax weights, then the weighted sums one 8-float column block at a time with
// the eight head accumulators in registers. The weights of all senders are known before the sums,
// so nothing is rescaled and the accumulators are stored once, not once per sender.
template <int V>
JP_INLINE void attention_rows_impl(const float* p, const float* qk, float* agg, int64_t rows,
                                   int64_t senders, int64_t dim, float* weights, float* lse) {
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
    if (lse != nullptr) {
      for (int h = 0; h < kAttentionHeads; ++h) {
        lse[r * kAttentionHeads + h] = m[h] + std::log(l[h]);
      }
    }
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

// ---- GEMM with a fused epilogue -----------------------------------------------------------------
//
// C = A B with B packed into column panels of NR = NV * L floats (K-major within a panel), A read
// in place (its rows are the pair rows, already contiguous: no packing copy). The register tile is
// MR rows x NR columns, MR * NV accumulators: AVX-512 12 x 32 (24 of 32 zmm registers), AVX2
// 6 x 16 (12 of 16 ymm), generic 4 x 8. One row block of MR rows computes all N columns panel by
// panel (B stays in L2: 64 KiB at D = 128), so the finished rows are still in L1 when the
// epilogue normalises them.

typedef float Vec16 __attribute__((vector_size(64)));

template <class V>
constexpr int kVecLanes = static_cast<int>(sizeof(V) / sizeof(float));

template <class V>
JP_INLINE V vload(const float* p) {
  V v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
template <class V>
JP_INLINE void vstore(float* p, V v) {
  __builtin_memcpy(p, &v, sizeof v);
}

// kFused: the memory and edge epilogues run per row block, right after its GEMM (AVX-512). The
// AVX2 tile, inlined into that loop, ran at half its GEMM speed (53 against 106 GFLOP/s: its
// sixteen registers did not survive the surrounding code), so AVX2 and generic run each GEMM over
// the whole tile and the epilogues after it.
template <class V, int MR, int NV, bool Fused, bool Bf16 = false>
struct Tile {
  static constexpr bool kFused = Fused;
  static constexpr bool kBf16 = Bf16;
  using Vector = V;
  static constexpr int kRows = MR;
  static constexpr int kVecs = NV;
  static constexpr int kLanesPerVec = kVecLanes<V>;
  static constexpr int kPanel = NV * kVecLanes<V>;
};
using TileAvx512 = Tile<Vec16, 12, 2, true>;
// The same tile and epilogues with bfloat16 products (KernelIsa::kAvx512Bf16): A and B rounded to
// bfloat16 (round to nearest even), each pair of products added into fp32 accumulators by one
// vdpbf16ps, twice the multiply-adds per instruction of the fp32 FMA.
using TileAvx512Bf16 = Tile<Vec16, 12, 2, true, true>;
using TileAvx2 = Tile<Vec, 6, 2, false>;
using TileGeneric = Tile<Vec, 4, 1, false>;
static_assert(TileAvx2::kRows <= TileAvx512::kRows && TileGeneric::kRows <= TileAvx512::kRows);

int64_t panel_width(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::kAvx512:
    case KernelIsa::kAvx512Bf16:
      return TileAvx512::kPanel;
    case KernelIsa::kAvx2:
      return TileAvx2::kPanel;
    case KernelIsa::kGeneric:
      break;
  }
  return TileGeneric::kPanel;
}

// c[MR, NV * L] = a[MR, K] bp[K, NV * L] (+ bias[NV * L] when not null; bp: one panel, row
// stride NV * L); a rows K apart, c rows ldc apart. K is a runtime value: a compile-time K = 128
// made the AVX2 tile half as fast (48 against 103 GFLOP/s).
template <class V, int MR, int NV>
JP_INLINE void micro_tile(const float* a, const float* bp, int64_t k, const float* bias, float* c,
                          int64_t ldc) {
  constexpr int L = kVecLanes<V>;
  V acc[MR][NV];
  V init[NV];
#pragma GCC unroll 4
  for (int v = 0; v < NV; ++v) init[v] = bias != nullptr ? vload<V>(bias + v * L) : V{};
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r) {
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) acc[r][v] = init[v];
  }
#pragma GCC unroll 4
  for (int64_t kk = 0; kk < k; ++kk) {
    V b[NV];
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) b[v] = vload<V>(bp + kk * (NV * L) + v * L);
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r) {
      const V av = V{} + a[r * k + kk];
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) acc[r][v] += av * b[v];
    }
  }
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r) {
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) vstore<V>(c + r * ldc + v * L, acc[r][v]);
  }
}

// fp32 -> bfloat16, round to nearest even (NaN stays NaN): the rounding of vcvtne2ps2bf16.
uint16_t to_bf16(float x) {
  uint32_t u;
  __builtin_memcpy(&u, &x, sizeof u);
  if ((u & 0x7fffffffu) > 0x7f800000u) return static_cast<uint16_t>((u >> 16) | 0x40u);
  u += 0x7fffu + ((u >> 16) & 1u);
  return static_cast<uint16_t>(u >> 16);
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define JP_TARGET_AVX512_BF16 __attribute__((target("arch=x86-64-v4,avx512bf16")))
#define JP_HAVE_BF16_VARIANT 1
#endif

#ifdef JP_HAVE_BF16_VARIANT
// c[MR, NV * 16] = a2[MR, K2] bp[K2, NV * 16] in bfloat16 pairs: a2 holds each row's (a[2i],
// a[2i+1]) as one 32-bit word (rows k2 words apart), bp one panel of pairs (B[2i][j], B[2i+1][j]),
// NV * 16 words per pair row. The accumulators start from bias (fp32) when not null.
template <int MR, int NV>
JP_TARGET_AVX512_BF16 JP_INLINE void micro_tile_bf16(const uint32_t* a2, const uint32_t* bp,
                                                     int64_t k2, const float* bias, float* c,
                                                     int64_t ldc) {
  __m512 acc[MR][NV];
  __m512 init[NV];
#pragma GCC unroll 4
  for (int v = 0; v < NV; ++v) {
    init[v] = bias != nullptr ? _mm512_loadu_ps(bias + v * 16) : _mm512_setzero_ps();
  }
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r) {
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) acc[r][v] = init[v];
  }
#pragma GCC unroll 2
  for (int64_t kk = 0; kk < k2; ++kk) {
    __m512bh bv[NV];
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) {
      bv[v] = (__m512bh)_mm512_loadu_si512(bp + kk * (NV * 16) + v * 16);
    }
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r) {
      const __m512bh av = (__m512bh)_mm512_set1_epi32(static_cast<int>(a2[r * k2 + kk]));
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) acc[r][v] = _mm512_dpbf16_ps(acc[r][v], av, bv[v]);
    }
  }
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r) {
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) _mm512_storeu_ps(c + r * ldc + v * 16, acc[r][v]);
  }
}

// The MR rows of a (K floats each) as bfloat16 pairs, K2 = ceil(K / 2) words per row (an odd K's
// last pair padded with 0).
template <int MR>
JP_TARGET_AVX512_BF16 JP_INLINE void rows_to_bf16(const float* a, int64_t k, uint32_t* a2) {
  const int64_t k2 = (k + 1) / 2;
  for (int r = 0; r < MR; ++r) {
    const float* row = a + r * k;
    uint32_t* out = a2 + r * k2;
    int64_t i = 0;
    for (; i + 32 <= k; i += 32) {
      const __m512bh v = _mm512_cvtne2ps_pbh(_mm512_loadu_ps(row + i + 16), _mm512_loadu_ps(row + i));
      _mm512_storeu_si512(out + i / 2, (__m512i)v);
    }
    for (; i < k; i += 2) {
      const uint32_t lo = to_bf16(row[i]);
      const uint32_t hi = i + 1 < k ? to_bf16(row[i + 1]) : 0u;
      out[i / 2] = lo | (hi << 16);
    }
  }
}

// Not inlined: row_block (compiled for no particular target) calls it; inside, the AVX512-BF16
// code is inlined. One call computes MR x N outputs (about 0.4 MFLOP at 12 x 128 x 128).
template <class T>
JP_TARGET_AVX512_BF16 __attribute__((noinline)) void row_block_bf16(const float* a,
                                                                    const PackedB& b, float* c,
                                                                    const float* bias) {
  constexpr int MR = T::kRows;
  const int64_t k2 = (b.k + 1) / 2;
  const int64_t n = b.n;
  thread_local std::vector<uint32_t> scratch(static_cast<size_t>(MR * (kMaxDim / 2)));
  uint32_t* a2 = scratch.data();
  rows_to_bf16<MR>(a, b.k, a2);
  const auto* bp = reinterpret_cast<const uint32_t*>(b.data.data());
  int64_t col = 0;
  for (; col + T::kPanel <= n; col += T::kPanel) {
    micro_tile_bf16<MR, T::kVecs>(a2, bp + col * k2, k2, bias != nullptr ? bias + col : nullptr,
                                  c + col, n);
  }
  if (col < n) {  // the last panel is one vector wide
    micro_tile_bf16<MR, 1>(a2, bp + col * k2, k2, bias != nullptr ? bias + col : nullptr, c + col,
                           n);
  }
}
#endif

// c[MR, N] = a[MR, K] B (+ bias) for one full row block (a: MR rows of K floats).
template <class T>
JP_INLINE void row_block(const float* a, const PackedB& b, float* c, const float* bias = nullptr) {
#ifdef JP_HAVE_BF16_VARIANT
  if constexpr (T::kBf16) {
    row_block_bf16<T>(a, b, c, bias);
    return;
  }
#endif
  using V = typename T::Vector;
  const int64_t k = b.k;
  const int64_t n = b.n;
  const float* bp = b.data.data();
  int64_t col = 0;
  for (; col + T::kPanel <= n; col += T::kPanel) {
    micro_tile<V, T::kRows, T::kVecs>(a, bp + col * k, k, bias != nullptr ? bias + col : nullptr,
                                      c + col, n);
  }
  if (col < n) {  // the last panel is one vector wide (N % 16 == 0, panels of 32)
    micro_tile<V, T::kRows, 1>(a, bp + col * k, k, bias != nullptr ? bias + col : nullptr, c + col,
                               n);
  }
}

// Row block of `count <= MR` rows: full blocks read a and write c in place; a partial block goes
// through zero-padded copies so that the register tile never reads or writes past the rows.
template <class T>
JP_INLINE void row_block_any(const float* a, int64_t count, const PackedB& b, const float* bias,
                             float* c, float* a_pad, float* c_pad) {
  if (count == T::kRows) {
    row_block<T>(a, b, c, bias);
    return;
  }
  std::fill(a_pad, a_pad + T::kRows * b.k, 0.f);
  std::copy(a, a + count * b.k, a_pad);
  row_block<T>(a_pad, b, c_pad, bias);
  std::copy(c_pad, c_pad + count * b.n, c);
}

// Per-thread scratch of the partial row blocks: MR x 1024 floats per buffer (48 KiB for AVX-512).
float* block_scratch(int which) {
  constexpr size_t kFloats = static_cast<size_t>(TileAvx512::kRows * kMaxDim);
  thread_local std::vector<float> buffers[3] = {
      std::vector<float>(kFloats), std::vector<float>(kFloats), std::vector<float>(kFloats)};
  return buffers[which].data();
}

template <class T>
JP_INLINE void gemm_impl(const float* a, int64_t m, const PackedB& b, const float* bias, float* c) {
  float* a_pad = block_scratch(0);
  float* c_pad = block_scratch(1);
  for (int64_t t0 = 0; t0 < m; t0 += T::kRows) {
    const int64_t count = std::min<int64_t>(T::kRows, m - t0);
    row_block_any<T>(a + t0 * b.k, count, b, bias, c + t0 * b.n, a_pad, c_pad);
  }
}

// Per row block: the memory GEMM into mem, memory_block on those rows, and for the block's rows
// below edge_pairs the edge GEMM into a block buffer and the edge update into edge.
template <class T, int V>
JP_INLINE void memory_edge_impl(const MemoryEdgeTile& t) {
  constexpr int MR = T::kRows;
  const int64_t de = t.w_mem->k;
  const int64_t dm = t.w_mem->n;
  const int64_t pairs = t.rows * t.senders;
  if constexpr (!T::kFused) {
    if (t.edge_projection != nullptr) {
      std::copy(t.edge_projection, t.edge_projection + pairs * dm, t.mem);
    } else {
      gemm_impl<T>(t.edge, pairs, *t.w_mem, nullptr, t.mem);
    }
    memory_block<V>(t.mem, 0, pairs, t.senders, t.recv, t.send, t.mem_gamma, t.mem_beta, dm, t.eps);
    if (t.edge_pairs > 0) {
      thread_local std::vector<float> g;
      if (static_cast<int64_t>(g.size()) < t.edge_pairs * de) {
        g.resize(static_cast<size_t>(t.edge_pairs * de));
      }
      gemm_impl<T>(t.mem, t.edge_pairs, *t.w_edge, nullptr, g.data());
      edge_update_rows_impl<V>(g.data(), t.edge_bias, t.g_gamma, t.g_beta, t.edge, t.e_gamma,
                               t.e_beta, t.edge_pairs, de, t.eps);
    }
    return;
  }
  float* a_pad = block_scratch(0);
  float* c_pad = block_scratch(1);
  float* g_blk = block_scratch(2);
  for (int64_t t0 = 0; t0 < pairs; t0 += MR) {
    const int64_t count = std::min<int64_t>(MR, pairs - t0);
    float* e_rows = t.edge + t0 * de;
    float* m_rows = t.mem + t0 * dm;
    // The block's memory rows (when partial, in c_pad: zero-padded rows the edge GEMM can read).
    float* m_blk = m_rows;
    if (t.edge_projection != nullptr) {
      // The GEMM's rows were computed once for several calls: copy them (zero-padded when
      // partial, as the edge GEMM below reads MR rows).
      const float* p_rows = t.edge_projection + t0 * dm;
      if (count < MR) {
        m_blk = c_pad;
        std::fill(c_pad + count * dm, c_pad + MR * dm, 0.f);
      }
      std::copy(p_rows, p_rows + count * dm, m_blk);
    } else if (count == MR) {
      row_block<T>(e_rows, *t.w_mem, m_rows);
    } else {
      std::fill(a_pad, a_pad + MR * de, 0.f);
      std::copy(e_rows, e_rows + count * de, a_pad);
      row_block<T>(a_pad, *t.w_mem, c_pad);
      m_blk = c_pad;
    }
    memory_block<V>(m_blk, t0, count, t.senders, t.recv, t.send, t.mem_gamma, t.mem_beta, dm,
                    t.eps);
    if (m_blk != m_rows) std::copy(m_blk, m_blk + count * dm, m_rows);
    const int64_t ge = std::min<int64_t>(count, t.edge_pairs - t0);
    if (ge > 0) {
      row_block<T>(m_blk, *t.w_edge, g_blk);
      edge_update_rows_impl<V>(g_blk, t.edge_bias, t.g_gamma, t.g_beta, e_rows, t.e_gamma, t.e_beta,
                               ge, de, t.eps);
    }
  }
}

template <class T>
JP_INLINE void memory_edge_dispatch(const MemoryEdgeTile& t) {
  if (t.w_mem->k == 128 && t.w_mem->n == 128) {
    memory_edge_impl<T, 16>(t);
  } else {
    memory_edge_impl<T, 0>(t);
  }
}

// ---- C += A^T B with A and B read in place ------------------------------------------------------
//
// For weight gradients: A [K, M] and B [K, N] row-major (pair rows x features), C [M, N]. The
// register tile is MR rows of C x NV vectors of columns; at each k it broadcasts MR consecutive
// floats of A's row k (the transposed read is a contiguous one) and loads NV vectors of B's row k.
template <class V, int MR, int NV>
JP_INLINE void micro_tile_tn(const float* a, int64_t lda, const float* b, int64_t ldb, int64_t k,
                             float* c, int64_t ldc) {
  constexpr int L = kVecLanes<V>;
  V acc[MR][NV];
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r) {
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) acc[r][v] = V{};
  }
#pragma GCC unroll 4
  for (int64_t kk = 0; kk < k; ++kk) {
    V bv[NV];
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) bv[v] = vload<V>(b + kk * ldb + v * L);
    const float* ak = a + kk * lda;
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r) {
      const V av = V{} + ak[r];
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) acc[r][v] += av * bv[v];
    }
  }
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r) {
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) {
      vstore<V>(c + r * ldc + v * L, vload<V>(c + r * ldc + v * L) + acc[r][v]);
    }
  }
}

// Rows r0 .. r0 + MR of C, all N columns: panels of NV vectors, then single vectors.
template <class V, int MR, int NV>
JP_INLINE void row_block_tn(const float* a, int64_t lda, const float* b, int64_t ldb, float* c,
                            int64_t n, int64_t k) {
  constexpr int L = kVecLanes<V>;
  int64_t col = 0;
  for (; col + NV * L <= n; col += NV * L) {
    micro_tile_tn<V, MR, NV>(a, lda, b + col, ldb, k, c + col, n);
  }
  for (; col < n; col += L) micro_tile_tn<V, MR, 1>(a, lda, b + col, ldb, k, c + col, n);
}

// All M rows: blocks of MR, the rest in blocks of 4, 2 and 1 (M is usually D = 128).
template <class V, int MR, int NV>
JP_INLINE void gemm_tn_impl(const float* a, int64_t lda, const float* b, int64_t ldb, float* c,
                            int64_t m, int64_t n, int64_t k) {
  int64_t r = 0;
  for (; r + MR <= m; r += MR) row_block_tn<V, MR, NV>(a + r, lda, b, ldb, c + r * n, n, k);
  for (; r + 4 <= m; r += 4) row_block_tn<V, 4, NV>(a + r, lda, b, ldb, c + r * n, n, k);
  for (; r + 2 <= m; r += 2) row_block_tn<V, 2, NV>(a + r, lda, b, ldb, c + r * n, n, k);
  for (; r < m; ++r) row_block_tn<V, 1, NV>(a + r, lda, b, ldb, c + r * n, n, k);
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define JP_TARGET_AVX512 __attribute__((target("arch=x86-64-v4")))
#define JP_TARGET_AVX2 __attribute__((target("arch=x86-64-v3")))
#define JP_HAVE_ISA_VARIANTS 1
#endif

#ifdef JP_HAVE_ISA_VARIANTS
JP_TARGET_AVX512 void gemm_avx512(const float* a, int64_t m, const PackedB& b, const float* bias,
                                  float* c) {
  gemm_impl<TileAvx512>(a, m, b, bias, c);
}
JP_TARGET_AVX2 void gemm_avx2(const float* a, int64_t m, const PackedB& b, const float* bias,
                              float* c) {
  gemm_impl<TileAvx2>(a, m, b, bias, c);
}
JP_TARGET_AVX512 void memory_edge_avx512(const MemoryEdgeTile& t) {
  memory_edge_dispatch<TileAvx512>(t);
}
JP_TARGET_AVX2 void memory_edge_avx2(const MemoryEdgeTile& t) { memory_edge_dispatch<TileAvx2>(t); }
#endif
#ifdef JP_HAVE_BF16_VARIANT
JP_TARGET_AVX512_BF16 void gemm_avx512_bf16(const float* a, int64_t m, const PackedB& b,
                                            const float* bias, float* c) {
  gemm_impl<TileAvx512Bf16>(a, m, b, bias, c);
}
JP_TARGET_AVX512_BF16 void memory_edge_avx512_bf16(const MemoryEdgeTile& t) {
  memory_edge_dispatch<TileAvx512Bf16>(t);
}
#endif
#ifdef JP_HAVE_ISA_VARIANTS
// AVX-512: 8 x 32 (16 zmm accumulators); AVX2: 6 x 16 (12 ymm).
JP_TARGET_AVX512 void gemm_tn_avx512(const float* a, int64_t lda, const float* b, int64_t ldb,
                                     float* c, int64_t m, int64_t n, int64_t k) {
  gemm_tn_impl<Vec16, 8, 2>(a, lda, b, ldb, c, m, n, k);
}
JP_TARGET_AVX2 void gemm_tn_avx2(const float* a, int64_t lda, const float* b, int64_t ldb, float* c,
                                 int64_t m, int64_t n, int64_t k) {
  gemm_tn_impl<Vec, 6, 2>(a, lda, b, ldb, c, m, n, k);
}
#endif
void gemm_tn_generic(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t m,
                     int64_t n, int64_t k) {
  gemm_tn_impl<Vec, 4, 1>(a, lda, b, ldb, c, m, n, k);
}

void gemm_generic(const float* a, int64_t m, const PackedB& b, const float* bias, float* c) {
  gemm_impl<TileGeneric>(a, m, b, bias, c);
}
void memory_edge_generic(const MemoryEdgeTile& t) { memory_edge_dispatch<TileGeneric>(t); }

// Floats of a packing of B [K, N]: bfloat16 packs hold a pair of rows in each 32-bit word.
int64_t packed_words(int64_t k, int64_t n, KernelIsa isa) {
  return (isa == KernelIsa::kAvx512Bf16 ? (k + 1) / 2 : k) * n;
}

void check_packed(const PackedB& b, const char* what) {
  JP_CHECK(b.k > 0 && b.n > 0 && b.k <= kMaxDim && b.n <= kMaxDim && b.n % 16 == 0 &&
               static_cast<int64_t>(b.data.size()) == packed_words(b.k, b.n, b.isa) &&
               isa_supported(b.isa),
           what, ": bad packed matrix (K ", b.k, ", N ", b.n, ")");
}

// B [K, N], element (kk, j) = at(kk, j), packed as bfloat16 pairs for kAvx512Bf16 (see PackedB).
template <class At>
PackedB pack_bf16_pairs(int64_t k, int64_t n, const At& at) {
  PackedB b;
  b.k = k;
  b.n = n;
  b.isa = KernelIsa::kAvx512Bf16;
  b.data.resize(static_cast<size_t>(packed_words(k, n, b.isa)));
  const int64_t panel = panel_width(b.isa);
  const int64_t k2 = (k + 1) / 2;
  float* out = b.data.data();
  for (int64_t col0 = 0; col0 < n; col0 += panel) {
    const int64_t width = std::min(panel, n - col0);
    for (int64_t i = 0; i < k2; ++i) {
      for (int64_t j = 0; j < width; ++j) {
        const uint32_t lo = to_bf16(at(2 * i, col0 + j));
        const uint32_t hi = 2 * i + 1 < k ? to_bf16(at(2 * i + 1, col0 + j)) : 0u;
        const uint32_t word = lo | (hi << 16);
        std::memcpy(out + i * width + j, &word, sizeof word);
      }
    }
    out += k2 * width;
  }
  return b;
}

}  // namespace

JP_KERNEL_CLONES
void attention_rows(const float* p, const float* qk, float* agg, int64_t rows, int64_t senders,
                    int64_t dim, float* lse) {
  check_dim(dim);
  JP_CHECK(senders >= 1, "attention_rows: no senders");
  // The softmax weights of one receiver: senders x 8 floats, reused across calls of a thread.
  thread_local std::vector<float> weights;
  if (static_cast<int64_t>(weights.size()) < senders * kAttentionHeads) {
    weights.resize(static_cast<size_t>(senders * kAttentionHeads));
  }
  if (dim == 128) {
    attention_rows_impl<16>(p, qk, agg, rows, senders, dim, weights.data(), lse);
  } else {
    attention_rows_impl<0>(p, qk, agg, rows, senders, dim, weights.data(), lse);
  }
}

JP_KERNEL_CLONES
void merge_attention_rows(float* agg, float* lse, const float* agg_b, const float* lse_b,
                          int64_t rows, int64_t dim) {
  check_dim(dim);
  const int nv = static_cast<int>(dim / kLanes);
  for (int64_t rh = 0; rh < rows * kAttentionHeads; ++rh) {
    const float top = std::max(lse[rh], lse_b[rh]);
    const float wa = std::exp(lse[rh] - top), wb = std::exp(lse_b[rh] - top);
    const float inv = 1.f / (wa + wb);
    const Vec va = splat(wa * inv), vb = splat(wb * inv);
    float* out = agg + rh * dim;
    const float* other = agg_b + rh * dim;
    for (int k = 0; k < nv; ++k) {
      store(out + k * kLanes, load(out + k * kLanes) * va + load(other + k * kLanes) * vb);
    }
    lse[rh] = top + std::log(wa + wb);
  }
}

JP_KERNEL_CLONES
void layer_norm_rows(float* x, int64_t rows, int64_t dim, const float* gamma, const float* beta,
                     float eps, bool relu) {
  check_dim(dim);
  const int nv = static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  for (int64_t r = 0; r < rows; ++r) {
    float* row = x + r * dim;
    float mean, rstd;
    moments(row, nv, inv_dim, eps, &mean, &rstd);
    if (relu) {
      normalize<true>(row, mean, rstd, gamma, beta, row, nv);
    } else {
      normalize<false>(row, mean, rstd, gamma, beta, row, nv);
    }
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

KernelIsa best_isa() {
  static const KernelIsa isa = [] {
#ifdef JP_HAVE_ISA_VARIANTS
    __builtin_cpu_init();
    // The features of x86-64-v4, the target the AVX-512 variants are compiled for.
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
        __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq") &&
        __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx2") &&
        __builtin_cpu_supports("fma")) {
      return KernelIsa::kAvx512;
    }
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return KernelIsa::kAvx2;
#endif
    return KernelIsa::kGeneric;
  }();
  return isa;
}

namespace {
// The CPU has AVX512-BF16 besides the AVX-512 of best_isa().
bool bf16_supported() {
  static const bool yes = [] {
#ifdef JP_HAVE_BF16_VARIANT
    __builtin_cpu_init();
    return best_isa() == KernelIsa::kAvx512 && __builtin_cpu_supports("avx512bf16");
#else
    return false;
#endif
  }();
  return yes;
}
}  // namespace

bool isa_supported(KernelIsa isa) {
  if (isa == KernelIsa::kAvx512Bf16) return bf16_supported();
  return static_cast<int>(isa) <= static_cast<int>(best_isa());
}

const char* isa_name(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::kAvx512Bf16:
      return "avx512-bf16";
    case KernelIsa::kAvx512:
      return "avx512";
    case KernelIsa::kAvx2:
      return "avx2";
    case KernelIsa::kGeneric:
      break;
  }
  return "generic";
}

PackedB pack_linear_weight(const float* w, int64_t n, int64_t k, int64_t ldw, KernelIsa isa) {
  JP_CHECK(n > 0 && k > 0 && n % 16 == 0 && n <= kMaxDim && k <= kMaxDim && ldw >= k,
           "pack_linear_weight: need N % 16 == 0, N and K in [1, 1024], ldw >= K; got N ", n,
           ", K ", k, ", ldw ", ldw);
  JP_CHECK(isa_supported(isa), "pack_linear_weight: ", isa_name(isa), " not supported here");
  if (isa == KernelIsa::kAvx512Bf16) {
    return pack_bf16_pairs(k, n, [&](int64_t kk, int64_t j) { return w[j * ldw + kk]; });
  }
  PackedB b;
  b.k = k;
  b.n = n;
  b.isa = isa;
  b.data.resize(static_cast<size_t>(k * n));
  const int64_t panel = panel_width(isa);
  float* out = b.data.data();
  // out[kk * width + j] = w[(col0 + j) * ldw + kk] per panel, in blocks of kBlock values of kk:
  // each weight row is read a cache line at a time and the block's writes stay in L1.
  constexpr int64_t kBlock = 16;
  for (int64_t col0 = 0; col0 < n; col0 += panel) {
    const int64_t width = std::min(panel, n - col0);
    for (int64_t kk0 = 0; kk0 < k; kk0 += kBlock) {
      const int64_t rows = std::min(kBlock, k - kk0);
      for (int64_t j = 0; j < width; ++j) {
        const float* src = w + (col0 + j) * ldw + kk0;
        float* dst = out + kk0 * width + j;
        for (int64_t t = 0; t < rows; ++t) dst[t * width] = src[t];
      }
    }
    out += k * width;
  }
  return b;
}

PackedB pack_matrix(const float* b, int64_t k, int64_t n, int64_t ldb, KernelIsa isa) {
  JP_CHECK(n > 0 && k > 0 && n % 16 == 0 && n <= kMaxDim && k <= kMaxDim && ldb >= n,
           "pack_matrix: need N % 16 == 0, N and K in [1, 1024], ldb >= N; got N ", n, ", K ", k,
           ", ldb ", ldb);
  JP_CHECK(isa_supported(isa), "pack_matrix: ", isa_name(isa), " not supported here");
  if (isa == KernelIsa::kAvx512Bf16) {
    return pack_bf16_pairs(k, n, [&](int64_t kk, int64_t j) { return b[kk * ldb + j]; });
  }
  PackedB packed;
  packed.k = k;
  packed.n = n;
  packed.isa = isa;
  packed.data.resize(static_cast<size_t>(k * n));
  const int64_t panel = panel_width(isa);
  float* out = packed.data.data();
  for (int64_t col0 = 0; col0 < n; col0 += panel) {
    const int64_t width = std::min(panel, n - col0);
    for (int64_t kk = 0; kk < k; ++kk, out += width) std::copy_n(b + kk * ldb + col0, width, out);
  }
  return packed;
}

void gemm(const float* a, int64_t m, const PackedB& b, float* c, const float* bias) {
  check_packed(b, "gemm");
  JP_CHECK(m >= 0, "gemm: negative row count");
  switch (b.isa) {
#ifdef JP_HAVE_BF16_VARIANT
    case KernelIsa::kAvx512Bf16:
      return gemm_avx512_bf16(a, m, b, bias, c);
#endif
#ifdef JP_HAVE_ISA_VARIANTS
    case KernelIsa::kAvx512:
      return gemm_avx512(a, m, b, bias, c);
    case KernelIsa::kAvx2:
      return gemm_avx2(a, m, b, bias, c);
#endif
    default:
      return gemm_generic(a, m, b, bias, c);
  }
}

void gemm_tn_acc(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t m,
                 int64_t n, int64_t k, KernelIsa isa) {
  JP_CHECK(m >= 0 && k >= 0 && n > 0 && n % 16 == 0 && lda >= m && ldb >= n,
           "gemm_tn_acc: need N % 16 == 0, lda >= M, ldb >= N; got M ", m, ", N ", n, ", K ", k);
  JP_CHECK(isa_supported(isa) && isa != KernelIsa::kAvx512Bf16, "gemm_tn_acc: ", isa_name(isa),
           " not supported here (fp32 only)");
  switch (isa) {
#ifdef JP_HAVE_ISA_VARIANTS
    case KernelIsa::kAvx512:
      return gemm_tn_avx512(a, lda, b, ldb, c, m, n, k);
    case KernelIsa::kAvx2:
      return gemm_tn_avx2(a, lda, b, ldb, c, m, n, k);
#endif
    default:
      return gemm_tn_generic(a, lda, b, ldb, c, m, n, k);
  }
}

void memory_edge_rows(const MemoryEdgeTile& t) {
  JP_CHECK(t.w_mem != nullptr, "memory_edge_rows: no memory weight");
  check_packed(*t.w_mem, "memory_edge_rows (memory weight)");
  check_dim(t.w_mem->n);
  check_dim(t.w_mem->k);
  JP_CHECK(t.rows >= 0 && t.senders >= 1 && t.edge_pairs >= 0 && t.edge_pairs <= t.rows * t.senders,
           "memory_edge_rows: bad rows ", t.rows, ", senders ", t.senders, ", edge pairs ",
           t.edge_pairs);
  if (t.edge_pairs > 0) {
    JP_CHECK(t.w_edge != nullptr, "memory_edge_rows: no edge weight");
    check_packed(*t.w_edge, "memory_edge_rows (edge weight)");
    JP_CHECK(
        t.w_edge->isa == t.w_mem->isa && t.w_edge->k == t.w_mem->n && t.w_edge->n == t.w_mem->k,
        "memory_edge_rows: the edge weight must be [D_e, D] packed for the same ISA");
  }
  switch (t.w_mem->isa) {
#ifdef JP_HAVE_BF16_VARIANT
    case KernelIsa::kAvx512Bf16:
      return memory_edge_avx512_bf16(t);
#endif
#ifdef JP_HAVE_ISA_VARIANTS
    case KernelIsa::kAvx512:
      return memory_edge_avx512(t);
    case KernelIsa::kAvx2:
      return memory_edge_avx2(t);
#endif
    default:
      return memory_edge_generic(t);
  }
}

}  // namespace jp::models::kernels
