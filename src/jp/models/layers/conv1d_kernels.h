// Row kernels of ActorNet's CPU inference path (architecture.md §4): 1-D convolutions with kernel 3 and
// padding 1 as one GEMM over channels-last im2col rows, GroupNorm with one group, and the FPN's
// linear x2 upsampling. Tensors are channels last: x[b, t, c] at x + (b * length + t) * channels.
// Compiled for AVX-512 / AVX2 / baseline with runtime dispatch (GCC target_clones).
#pragma once

#include <cstdint>

namespace jp::models::kernels {

// Output length of a kernel-3, padding-1 convolution with this stride.
constexpr int64_t conv3_out_length(int64_t length, int64_t stride) {
  return (length - 1) / stride + 1;
}

// im2col rows of a kernel-3, padding-1 convolution, columns in (channel, tap) order, so that the
// GEMM's right operand is the Conv1d weight [O, C, 3] viewed as [O, 3C] and transposed:
//   col[b, t, 3 c + k] = x[b, stride * t + k - 1, c], 0 outside [0, length),
// for t < conv3_out_length(length, stride). col: [batch, L_out, 3 * channels].
void conv3_im2col(const float* x, float* col, int64_t batch, int64_t length, int64_t channels,
                  int64_t stride);

// GroupNorm with one group (torch's biased variance over each sample's length x channels block),
// the per-channel affine, an optional residual and an optional ReLU:
//   y[b, t - from, c] = act((x[b, t, c] - mean_b) * rstd_b * gamma[c] + beta[c] + res[b, t, c])
// for from <= t < length. The statistics use all time steps; only steps from `from` on are
// written, so y is [batch, length - from, channels]. y may be x (from == 0); residual may be
// null, else [batch, length, channels].
void group_norm1(const float* x, float* y, const float* gamma, const float* beta,
                 const float* residual, int64_t batch, int64_t length, int64_t channels,
                 float eps, bool relu, int64_t from);

// The adjoint of conv3_im2col (the training path's input gradient): for each sample, d_x is
// overwritten with the sum over the columns that read each element,
//   dx[b, s, c] = sum of col[b, t, 3 c + k] over (t, k) with stride * t + k - 1 == s.
// col: [batch, conv3_out_length(length, stride), 3 * channels], dx: [batch, length, channels].
void conv3_col2im(const float* col, float* dx, int64_t batch, int64_t length, int64_t channels,
                  int64_t stride);

// The backward of group_norm1 (from = 0) for whole samples. x is the GroupNorm's input, y the
// forward's output act(norm(x) + residual), dy the gradient of y. With z = norm(x) + residual
// and d_z = dy, masked by y > 0 when relu:
//   dx[b] = rstd_b (g - mean(g) - xhat mean(g xhat)), g = d_z gamma, xhat = (x - mean_b) rstd_b,
//   dgamma[b, c] = sum_t d_z xhat and dbeta[b, c] = sum_t d_z (per sample: the caller sums them),
//   dres = d_z when dres is not null (the residual's gradient).
// The statistics are recomputed as group_norm1 computes them. dx may be dy.
void group_norm1_backward(const float* x, const float* y, const float* dy, const float* gamma,
                          float* dx, float* dres, float* dgamma, float* dbeta, int64_t batch,
                          int64_t length, int64_t channels, float eps, bool relu);

// y += upsample(x), the linear interpolation of F.interpolate(mode='linear',
// align_corners=False) from `length` to 2 * length steps (scale 0.5, as torch computes it).
// x: [batch, length, channels], y: [batch, 2 * length, channels].
void add_upsampled2(const float* x, float* y, int64_t batch, int64_t length, int64_t channels);

}  // namespace jp::models::kernels
