// Floating-point primitives that reproduce, bit for bit, the arithmetic the SIMPL reference
// preprocessing runs through (numpy 1.24 + OpenBLAS 0.3.21 + torch 1.13, simpl-spec.md §8A.8).
//
// Why this exists: the golden tests compare float32 arrays at 1e-5, and scene-frame positions
// reach a few hundred metres where one float32 ulp is 1.5e-5-3e-5, so "close" is not enough; the
// operations must round like the reference does:
//  - numpy's float32 np.cos/np.sin are not libm's: numpy runs a vectorised Cody-Waite reduction
//    plus minimax polynomials with fused multiply-adds (max error 1.49 ulp), reproduced by
//    np_cos_f32/np_sin_f32 below for |x| within the reduction range (libm beyond, like numpy).
//  - `a.dot(R)` on 2-D float32/float64 arrays goes to OpenBLAS gemm/dot kernels, which accumulate
//    the k = 0 product and then fuse the k = 1 product into it: fma(a1, b1, a0 * b0).
//  - `a.dot(R)` with a 3-D float32 `a` (the scene-frame transform of [N, T, 2]) goes through
//    numpy's generic N-d dot, which rounds the k = 1 product and fuses the k = 0 one:
//    fma(a0, b0, a1 * b1).
//  - torch's float32 `norm(dim=-1)` of 2-vectors: sqrt(fma(y, y, x * x)) (rpe.cpp).
//  The two dot orders and the norm were pinned down against the golden files: with them every
//  float32 array of all shared scenarios is bit-identical to the reference (scene golden test);
//  any other choice leaves 1-ulp differences that reach 3e-5 at scene-frame magnitudes.
// No compiler contraction is relied on: fma_f32 is exact without hardware FMA. Code including this
// header must be compiled with -ffp-contract=off (the jp_scene target sets it), so that `a * b + c`
// rounds twice as in the reference.
#pragma once

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace jp::scene::numerics {

// Correctly rounded float32 fused multiply-add without relying on an FMA instruction: the product
// of two floats is exact in double; the sum is formed in double with round-to-odd (TwoSum gives
// the exact error), and round-to-odd at >= 2 extra bits makes the final rounding to float exact.
inline float fma_f32(float a, float b, float c) {
  const double p = static_cast<double>(a) * static_cast<double>(b);
  const double cd = static_cast<double>(c);
  double s = p + cd;
  const double bb = s - p;
  const double err = (p - (s - bb)) + (cd - bb);
  if (err != 0.0) {
    uint64_t bits = std::bit_cast<uint64_t>(s);
    if ((bits & 1u) == 0) {
      // Move to the odd neighbour on the side of the exact value.
      bits = ((err > 0.0) == (s > 0.0)) ? bits + 1 : bits - 1;
      s = std::bit_cast<double>(bits);
    }
  }
  return static_cast<float>(s);
}

// OpenBLAS's 2-term dot products (gemm / dot kernels): fma(a1, b1, round(a0 * b0)).
inline float blas_dot2_f32(float a0, float b0, float a1, float b1) {
  return fma_f32(a1, b1, a0 * b0);
}
// numpy's N-d (ndim > 2) float32 dot of 2-term rows: fma(a0, b0, round(a1 * b1)).
inline float numpy_nd_dot2_f32(float a0, float b0, float a1, float b1) {
  return fma_f32(a0, b0, a1 * b1);
}
inline double blas_dot2_f64(double a0, double b0, double a1, double b1) {
  return std::fma(a1, b1, a0 * b0);
}

// The fused multiply-add used by the kernels below: the exact emulation, or the instruction.
struct EmulatedFma {
  static float fma(float a, float b, float c) { return fma_f32(a, b, c); }
};

namespace detail {

// numpy's simd_sincos_f32 (loops_trigonometric.dispatch), one lane, both results at once.
template <typename Fma>
inline void np_sincos_f32(float x, float* cos_out, float* sin_out) {
  if (std::isnan(x)) {
    *cos_out = *sin_out = x;
    return;
  }
  const float ax = std::fabs(x);
  if (!(ax <= 71476.0625f)) *cos_out = std::cos(x);  // numpy calls libm beyond the
  if (!(ax <= 117435.992f)) *sin_out = std::sin(x);  // Cody-Waite range
  if (!(ax <= 117435.992f)) return;
  constexpr float kTwoOverPi = 0x1.45f306p-1f;
  constexpr float kPio2High = -0x1.921fb0p+00f;
  constexpr float kPio2Med = -0x1.5110b4p-22f;
  constexpr float kPio2Low = -0x1.846988p-48f;
  constexpr float kRintMagic = 0x1.800000p+23f;
  // Quadrant: round to nearest even via the magic-number trick (float arithmetic).
  const float scaled = x * kTwoOverPi;
  const float quadrant = (scaled + kRintMagic) - kRintMagic;
  // Cody-Waite reduction x* = x - q * pi/2 in three fused steps.
  float r = Fma::fma(quadrant, kPio2High, x);
  r = Fma::fma(quadrant, kPio2Med, r);
  r = Fma::fma(quadrant, kPio2Low, r);
  const float r2 = r * r;
  float cos_poly = Fma::fma(0x1.98e616p-16f, r2, -0x1.6c06dcp-10f);
  cos_poly = Fma::fma(cos_poly, r2, 0x1.55553cp-05f);
  cos_poly = Fma::fma(cos_poly, r2, -0x1.000000p-01f);
  cos_poly = Fma::fma(cos_poly, r2, 0x1.000000p+00f);
  float sin_poly = Fma::fma(0x1.7d3bbcp-19f, r2, -0x1.a06bbap-13f);
  sin_poly = Fma::fma(sin_poly, r2, 0x1.11119ap-07f);
  sin_poly = Fma::fma(sin_poly, r2, -0x1.555556p-03f);
  sin_poly = Fma::fma(sin_poly, r2, 0.0f);
  sin_poly = Fma::fma(sin_poly, r, r);
  const int32_t iq = static_cast<int32_t>(quadrant);  // integral already
  // sin: quadrant parity picks the polynomial, bit 1 the sign; cos: the same for iq + 1.
  float sin_result = (iq & 1) == 0 ? sin_poly : cos_poly;
  if ((iq & 2) == 2) sin_result = 0.0f - sin_result;
  *sin_out = sin_result;
  if (ax <= 71476.0625f) {
    const int32_t ic = iq + 1;
    float cos_result = (ic & 1) == 0 ? sin_poly : cos_poly;
    if ((ic & 2) == 2) cos_result = 0.0f - cos_result;
    *cos_out = cos_result;
  }
}

}  // namespace detail

// numpy float32 np.cos / np.sin (numpy >= 1.22 on an FMA3 machine), bit-exact.
inline float np_cos_f32(float x) {
  float c, s;
  detail::np_sincos_f32<EmulatedFma>(x, &c, &s);
  return c;
}
inline float np_sin_f32(float x) {
  float c, s;
  detail::np_sincos_f32<EmulatedFma>(x, &c, &s);
  return s;
}

// Array kernels, bit-identical to the scalar functions above; they use the FMA instruction when
// the CPU has one (checked once at run time) and the emulation otherwise.
// cos_sin[2k], cos_sin[2k + 1] = np.cos(x[k]), np.sin(x[k]).
void np_sincos_f32_array(const float* x, size_t n, float* cos_sin);
// out[k] = (in[k] - origin) . rot for n row vectors, rot = [[c, -s], [s, c]] row-major, rounded
// like numpy's N-d float32 dot (numpy_nd_dot2_f32) or like OpenBLAS gemm (blas_dot2_f32).
enum class DotRounding { kNumpyNd, kBlasGemm };
void rotate_rows_f32(const float* in, size_t n, float origin_x, float origin_y, const float* rot,
                     DotRounding rounding, float* out);
// Whether the kernels run on the FMA instruction on this machine.
bool has_hardware_fma();

}  // namespace jp::scene::numerics
