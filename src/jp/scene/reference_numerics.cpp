#include "jp/scene/reference_numerics.h"

namespace jp::scene::numerics {

namespace {

template <typename Fma>
[[gnu::always_inline]] inline void sincos_kernel(const float* x, size_t n, float* cos_sin) {
  for (size_t k = 0; k < n; ++k) {
    detail::np_sincos_f32<Fma>(x[k], &cos_sin[2 * k], &cos_sin[2 * k + 1]);
  }
}

template <typename Fma>
[[gnu::always_inline]] inline void rotate_kernel(const float* in, size_t n, float ox, float oy,
                                                 const float* rot, DotRounding rounding,
                                                 float* out) {
  if (rounding == DotRounding::kNumpyNd) {
    // fma(a0, b0, round(a1 * b1)), see numpy_nd_dot2_f32.
    for (size_t k = 0; k < n; ++k) {
      const float px = in[2 * k] - ox, py = in[2 * k + 1] - oy;
      out[2 * k] = Fma::fma(px, rot[0], py * rot[2]);
      out[2 * k + 1] = Fma::fma(px, rot[1], py * rot[3]);
    }
  } else {
    // fma(a1, b1, round(a0 * b0)), see blas_dot2_f32.
    for (size_t k = 0; k < n; ++k) {
      const float px = in[2 * k] - ox, py = in[2 * k + 1] - oy;
      out[2 * k] = Fma::fma(py, rot[2], px * rot[0]);
      out[2 * k + 1] = Fma::fma(py, rot[3], px * rot[1]);
    }
  }
}

void sincos_emulated(const float* x, size_t n, float* cos_sin) {
  sincos_kernel<EmulatedFma>(x, n, cos_sin);
}
void rotate_emulated(const float* in, size_t n, float ox, float oy, const float* rot,
                     DotRounding rounding, float* out) {
  rotate_kernel<EmulatedFma>(in, n, ox, oy, rot, rounding, out);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define JP_HAVE_FMA_DISPATCH 1
// The instruction computes the same correctly rounded fused result as fma_f32.
struct HardwareFma {
  [[gnu::always_inline]] static inline float fma(float a, float b, float c) {
    return __builtin_fmaf(a, b, c);
  }
};
[[gnu::target("fma")]] void sincos_hardware(const float* x, size_t n, float* cos_sin) {
  sincos_kernel<HardwareFma>(x, n, cos_sin);
}
[[gnu::target("fma")]] void rotate_hardware(const float* in, size_t n, float ox, float oy,
                                            const float* rot, DotRounding rounding, float* out) {
  rotate_kernel<HardwareFma>(in, n, ox, oy, rot, rounding, out);
}
#endif

}  // namespace

bool has_hardware_fma() {
#ifdef JP_HAVE_FMA_DISPATCH
  static const bool has = __builtin_cpu_supports("fma");
  return has;
#else
  return false;
#endif
}

void np_sincos_f32_array(const float* x, size_t n, float* cos_sin) {
#ifdef JP_HAVE_FMA_DISPATCH
  if (has_hardware_fma()) return sincos_hardware(x, n, cos_sin);
#endif
  sincos_emulated(x, n, cos_sin);
}

void rotate_rows_f32(const float* in, size_t n, float origin_x, float origin_y, const float* rot,
                     DotRounding rounding, float* out) {
#ifdef JP_HAVE_FMA_DISPATCH
  if (has_hardware_fma()) return rotate_hardware(in, n, origin_x, origin_y, rot, rounding, out);
#endif
  rotate_emulated(in, n, origin_x, origin_y, rot, rounding, out);
}

}  // namespace jp::scene::numerics
