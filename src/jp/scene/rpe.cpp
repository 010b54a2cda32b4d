#include "jp/scene/rpe.h"

#include <cmath>
#include <vector>

#include "jp/core/check.h"
#include "jp/scene/reference_numerics.h"

namespace jp::scene {

namespace {

// torch's vectorised p = 2 last-dim norm reduction, compiled with FMA: acc = x * x (rounded),
// then acc = fma(y, y, acc); sqrt in float. Bit-exact against the golden RPE.
template <typename Fma>
[[gnu::always_inline]] inline float norm2(float x, float y) {
  return std::sqrt(Fma::fma(y, y, x * x));
}

// One sender row i over all receivers j. Branch-free and alias-free so that it vectorises;
// every operation but the norm's FMA is a separate rounding, as the separate torch ops are.
template <typename Fma>
[[gnu::always_inline]] inline void rpe_row(
    const float* __restrict cx, const float* __restrict cy, const float* __restrict vx,
    const float* __restrict vy, const float* __restrict vn, size_t n, size_t i,
    float* __restrict cos_heading, float* __restrict sin_heading, float* __restrict cos_bearing,
    float* __restrict sin_bearing, float* __restrict distance) {
  // torch promotes the Python scalar 1e-10 to the tensor dtype.
  constexpr float kEps = 1e-10f;
  const float cix = cx[i], ciy = cy[i], vix = vx[i], viy = vy[i], vni = vn[i];
  for (size_t j = 0; j < n; ++j) {
    const float dx = cx[j] - cix;
    const float dy = cy[j] - ciy;
    const float dist = norm2<Fma>(dx, dy);
    const float heading_den = vn[j] * vni + kEps;
    const float bearing_den = vn[j] * dist + kEps;
    cos_heading[j] = (vx[j] * vix + vy[j] * viy) / heading_den;
    sin_heading[j] = (vx[j] * viy - vy[j] * vix) / heading_den;
    cos_bearing[j] = (vx[j] * dx + vy[j] * dy) / bearing_den;
    sin_bearing[j] = (vx[j] * dy - vy[j] * dx) / bearing_den;
    distance[j] = (dist * 2.0f) / 100.0f;
  }
}

template <typename Fma>
[[gnu::always_inline]] inline void rpe_kernel(const float* cx, const float* cy, const float* vx,
                                              const float* vy, const float* vn, size_t n,
                                              float* out) {
  const size_t plane = n * n;
  for (size_t i = 0; i < n; ++i) {
    rpe_row<Fma>(cx, cy, vx, vy, vn, n, i, out + kRpeCosHeading * plane + i * n,
                 out + kRpeSinHeading * plane + i * n, out + kRpeCosBearing * plane + i * n,
                 out + kRpeSinBearing * plane + i * n, out + kRpeDistance * plane + i * n);
  }
}

void rpe_emulated(const float* cx, const float* cy, const float* vx, const float* vy,
                  const float* vn, size_t n, float* out) {
  rpe_kernel<numerics::EmulatedFma>(cx, cy, vx, vy, vn, n, out);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define JP_HAVE_RPE_DISPATCH 1
struct HardwareFma {
  [[gnu::always_inline]] static inline float fma(float a, float b, float c) {
    return __builtin_fmaf(a, b, c);
  }
};
// AVX2 + FMA: the receiver loop vectorises 8-wide (sqrt, division and FMA are exact in SIMD too).
[[gnu::target("avx2,fma")]] void rpe_avx2(const float* cx, const float* cy, const float* vx,
                                          const float* vy, const float* vn, size_t n, float* out) {
  rpe_kernel<HardwareFma>(cx, cy, vx, vy, vn, n, out);
}
bool has_avx2_fma() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
}
#endif

}  // namespace

float torch_norm2_f32(float x, float y) { return norm2<numerics::EmulatedFma>(x, y); }

void compute_rpe(std::span<const float> ctrs_S, std::span<const float> vecs_S, float* out) {
  JP_CHECK(ctrs_S.size() == vecs_S.size() && ctrs_S.size() % 2 == 0,
           "compute_rpe: ctrs and vecs must both be [N, 2]");
  const size_t n = ctrs_S.size() / 2;
  // Structure of arrays for the receiver loop.
  std::vector<float> buffer(5 * n);
  float* cx = buffer.data();
  float* cy = cx + n;
  float* vx = cy + n;
  float* vy = vx + n;
  float* vn = vy + n;
  for (size_t k = 0; k < n; ++k) {
    cx[k] = ctrs_S[2 * k];
    cy[k] = ctrs_S[2 * k + 1];
    vx[k] = vecs_S[2 * k];
    vy[k] = vecs_S[2 * k + 1];
    vn[k] = torch_norm2_f32(vx[k], vy[k]);
  }
#ifdef JP_HAVE_RPE_DISPATCH
  if (has_avx2_fma()) return rpe_avx2(cx, cy, vx, vy, vn, n, out);
#endif
  rpe_emulated(cx, cy, vx, vy, vn, n, out);
}

}  // namespace jp::scene
