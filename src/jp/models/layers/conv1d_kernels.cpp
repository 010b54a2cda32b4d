#include "jp/models/layers/conv1d_kernels.h"

#include <algorithm>
#include <cmath>

#include "jp/models/layers/vec8.h"

namespace jp::models::kernels {

namespace {

using namespace vec8;

// Sum of x[0, n) in 16 lanes plus a scalar tail.
JP_INLINE float sum(const float* x, int64_t n) {
  Vec s0 = {}, s1 = {};
  int64_t i = 0;
  for (; i + 2 * kLanes <= n; i += 2 * kLanes) {
    s0 += load(x + i);
    s1 += load(x + i + kLanes);
  }
  float tail = 0.f;
  for (; i < n; ++i) tail += x[i];
  return hsum(s0 + s1) + tail;
}

// Sum of (x - m)^2 over x[0, n).
JP_INLINE float centred_squares(const float* x, int64_t n, float m) {
  const Vec mv = splat(m);
  Vec q0 = {}, q1 = {};
  int64_t i = 0;
  for (; i + 2 * kLanes <= n; i += 2 * kLanes) {
    const Vec c0 = load(x + i) - mv;
    const Vec c1 = load(x + i + kLanes) - mv;
    q0 += c0 * c0;
    q1 += c1 * c1;
  }
  float tail = 0.f;
  for (; i < n; ++i) tail += (x[i] - m) * (x[i] - m);
  return hsum(q0 + q1) + tail;
}

template <bool Relu, bool Residual>
JP_INLINE void normalize_rows(const float* x, float* y, const float* gamma, const float* beta,
                              const float* res, int64_t rows, int64_t channels, float mean,
                              float rstd) {
  const Vec mv = splat(mean), rv = splat(rstd);
  for (int64_t t = 0; t < rows; ++t) {
    const float* xr = x + t * channels;
    float* yr = y + t * channels;
    const float* rr = Residual ? res + t * channels : nullptr;
    int64_t c = 0;
    for (; c + kLanes <= channels; c += kLanes) {
      Vec v = (load(xr + c) - mv) * (load(gamma + c) * rv) + load(beta + c);
      if (Residual) v += load(rr + c);
      if (Relu) v = relu(v);
      store(yr + c, v);
    }
    for (; c < channels; ++c) {
      float v = (xr[c] - mean) * (gamma[c] * rstd) + beta[c];
      if (Residual) v += rr[c];
      if (Relu) v = v > 0.f ? v : 0.f;
      yr[c] = v;
    }
  }
}

}  // namespace

JP_KERNEL_CLONES
void conv3_im2col(const float* x, float* col, int64_t batch, int64_t length, int64_t channels,
                  int64_t stride) {
  const int64_t out_length = conv3_out_length(length, stride);
  for (int64_t b = 0; b < batch; ++b) {
    const float* xb = x + b * length * channels;
    for (int64_t t = 0; t < out_length; ++t) {
      float* row = col + (b * out_length + t) * 3 * channels;
      const int64_t center = stride * t;
      const float* left = center >= 1 ? xb + (center - 1) * channels : nullptr;
      const float* mid = xb + center * channels;
      const float* right = center + 1 < length ? xb + (center + 1) * channels : nullptr;
      for (int64_t c = 0; c < channels; ++c) {
        row[3 * c] = left != nullptr ? left[c] : 0.f;
        row[3 * c + 1] = mid[c];
        row[3 * c + 2] = right != nullptr ? right[c] : 0.f;
      }
    }
  }
}

JP_KERNEL_CLONES
void group_norm1(const float* x, float* y, const float* gamma, const float* beta,
                 const float* residual, int64_t batch, int64_t length, int64_t channels,
                 float eps, bool relu, int64_t from) {
  const int64_t n = length * channels;
  const float inv_n = 1.f / static_cast<float>(n);
  for (int64_t b = 0; b < batch; ++b) {
    const float* xb = x + b * n;
    const float mean = sum(xb, n) * inv_n;
    const float rstd = 1.f / std::sqrt(centred_squares(xb, n, mean) * inv_n + eps);
    const float* xs = xb + from * channels;
    float* ys = y + b * (length - from) * channels;
    const int64_t rows = length - from;
    if (residual != nullptr) {
      const float* rs = residual + b * n + from * channels;
      if (relu) {
        normalize_rows<true, true>(xs, ys, gamma, beta, rs, rows, channels, mean, rstd);
      } else {
        normalize_rows<false, true>(xs, ys, gamma, beta, rs, rows, channels, mean, rstd);
      }
    } else if (relu) {
      normalize_rows<true, false>(xs, ys, gamma, beta, nullptr, rows, channels, mean, rstd);
    } else {
      normalize_rows<false, false>(xs, ys, gamma, beta, nullptr, rows, channels, mean, rstd);
    }
  }
}

JP_KERNEL_CLONES
void conv3_col2im(const float* col, float* dx, int64_t batch, int64_t length, int64_t channels,
                  int64_t stride) {
  const int64_t out_length = conv3_out_length(length, stride);
  for (int64_t b = 0; b < batch; ++b) {
    float* xb = dx + b * length * channels;
    std::fill(xb, xb + length * channels, 0.f);
    for (int64_t t = 0; t < out_length; ++t) {
      const float* row = col + (b * out_length + t) * 3 * channels;
      const int64_t center = stride * t;
      float* left = center >= 1 ? xb + (center - 1) * channels : nullptr;
      float* mid = xb + center * channels;
      float* right = center + 1 < length ? xb + (center + 1) * channels : nullptr;
      for (int64_t c = 0; c < channels; ++c) {
        if (left != nullptr) left[c] += row[3 * c];
        mid[c] += row[3 * c + 1];
        if (right != nullptr) right[c] += row[3 * c + 2];
      }
    }
  }
}

namespace {

// group_norm1_backward's first pass over one sample's rows: d_z (into dz) and the per-channel
// sums dbeta += d_z, dgamma += d_z xhat.
template <bool Relu>
JP_INLINE void norm_backward_sums(const float* x, const float* y, const float* dy, float* dz,
                                  float* dgamma, float* dbeta, int64_t rows, int64_t channels,
                                  float mean, float rstd) {
  const Vec mv = splat(mean), rv = splat(rstd);
  for (int64_t t = 0; t < rows; ++t) {
    const int64_t o = t * channels;
    int64_t c = 0;
    for (; c + kLanes <= channels; c += kLanes) {
      Vec d = load(dy + o + c);
      if (Relu) d = load(y + o + c) > 0.f ? d : Vec{};
      store(dz + o + c, d);
      store(dbeta + c, load(dbeta + c) + d);
      store(dgamma + c, load(dgamma + c) + d * ((load(x + o + c) - mv) * rv));
    }
    for (; c < channels; ++c) {
      const float d = Relu && !(y[o + c] > 0.f) ? 0.f : dy[o + c];
      dz[o + c] = d;
      dbeta[c] += d;
      dgamma[c] += d * ((x[o + c] - mean) * rstd);
    }
  }
}

}  // namespace

JP_KERNEL_CLONES
void group_norm1_backward(const float* x, const float* y, const float* dy, const float* gamma,
                          float* dx, float* dres, float* dgamma, float* dbeta, int64_t batch,
                          int64_t length, int64_t channels, float eps, bool relu) {
  const int64_t n = length * channels;
  const float inv_n = 1.f / static_cast<float>(n);
  for (int64_t b = 0; b < batch; ++b) {
    const float* xb = x + b * n;
    float* dxb = dx + b * n;
    float* dg = dgamma + b * channels;
    float* db = dbeta + b * channels;
    const float mean = sum(xb, n) * inv_n;
    const float rstd = 1.f / std::sqrt(centred_squares(xb, n, mean) * inv_n + eps);
    std::fill(dg, dg + channels, 0.f);
    std::fill(db, db + channels, 0.f);
    // Pass 1: d_z (into dx, and dres), and the per-channel sums.
    if (relu) {
      norm_backward_sums<true>(xb, y + b * n, dy + b * n, dxb, dg, db, length, channels, mean,
                               rstd);
    } else {
      norm_backward_sums<false>(xb, y + b * n, dy + b * n, dxb, dg, db, length, channels, mean,
                                rstd);
    }
    if (dres != nullptr) std::copy(dxb, dxb + n, dres + b * n);
    // mean(g) and mean(g xhat) from the per-channel sums.
    float sum_g = 0.f, sum_gx = 0.f;
    for (int64_t c = 0; c < channels; ++c) {
      sum_g += gamma[c] * db[c];
      sum_gx += gamma[c] * dg[c];
    }
    const float a = sum_g * inv_n, bx = sum_gx * inv_n;
    // Pass 2: dx = rstd (d_z gamma - a - xhat bx), in place over d_z.
    const Vec mv = splat(mean), rv = splat(rstd), av = splat(a), bv = splat(bx);
    for (int64_t t = 0; t < length; ++t) {
      const int64_t o = t * channels;
      int64_t c = 0;
      for (; c + kLanes <= channels; c += kLanes) {
        const Vec xhat = (load(xb + o + c) - mv) * rv;
        store(dxb + o + c, rv * (load(dxb + o + c) * load(gamma + c) - av - xhat * bv));
      }
      for (; c < channels; ++c) {
        const float xhat = (xb[o + c] - mean) * rstd;
        dxb[o + c] = rstd * (dxb[o + c] * gamma[c] - a - xhat * bx);
      }
    }
  }
}

JP_KERNEL_CLONES
void add_upsampled2(const float* x, float* y, int64_t batch, int64_t length, int64_t channels) {
  const int64_t out_length = 2 * length;
  // torch's area_pixel_compute_source_index with align_corners=False: src = max(scale * (d +
  // 0.5) - 0.5, 0), i0 = floor(src), i1 = i0 + (i0 < length - 1), lambda1 = src - i0.
  const float scale = static_cast<float>(length) / static_cast<float>(out_length);
  for (int64_t d = 0; d < out_length; ++d) {
    const float src = std::max(scale * (static_cast<float>(d) + 0.5f) - 0.5f, 0.f);
    const int64_t i0 = static_cast<int64_t>(src);
    const int64_t i1 = i0 + (i0 < length - 1 ? 1 : 0);
    const float l1 = src - static_cast<float>(i0);
    const float l0 = 1.f - l1;
    const Vec l0v = splat(l0), l1v = splat(l1);
    for (int64_t b = 0; b < batch; ++b) {
      const float* a = x + (b * length + i0) * channels;
      const float* c = x + (b * length + i1) * channels;
      float* yr = y + (b * out_length + d) * channels;
      int64_t k = 0;
      for (; k + kLanes <= channels; k += kLanes) {
        store(yr + k, load(yr + k) + (l0v * load(a + k) + l1v * load(c + k)));
      }
      for (; k < channels; ++k) yr[k] += l0 * a[k] + l1 * c[k];
    }
  }
}

}  // namespace jp::models::kernels
