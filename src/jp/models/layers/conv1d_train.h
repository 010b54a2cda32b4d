// ActorNet's convolutions in training on our kernels (architecture.md §4, "ActorNet in
// training"): one autograd node per Conv1d -> GroupNorm (-> + residual) (-> ReLU) in the
// channels-last layout of the inference kernels, forward on those kernels (im2col rows, the packed
// GEMM, the fused GroupNorm rows) and a hand-written backward (the GroupNorm's backward per
// sample, d_x by the packed GEMM and col2im, d_W by gemm_tn_acc), instead of ATen's oneDNN
// convolution, GroupNorm, add and ReLU nodes with their graph bookkeeping.
#pragma once

#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/normalization.h>
#include <torch/types.h>

#include <cstdint>

namespace jp::models::channels_last {

// True when conv (kernel 1 with padding 0, or kernel 3 with padding 1; stride any; no bias,
// dilation 1, one group, zero padding, a multiple of 16 output channels, at most 1024 of them and
// C_in k <= 1024) and the one-group affine GroupNorm after it can train on conv_norm_train: CPU
// float32 parameters, the weight contiguous.
bool train_kernels_take(const torch::nn::Conv1dImpl& conv, const torch::nn::GroupNormImpl& norm);

// y = act(norm(conv(x)) + residual) for x [B, L, C_in] contiguous -> [B, L', C_out] channels
// last (CPU float32, no autocast; conv and norm as train_kernels_take says), with autograd
// (gradients of x, the conv weight, the GroupNorm's weight and bias and the residual). residual:
// undefined, or [B, L', C_out] contiguous. The same maths as the ATen modules to rounding
// (tests/models/actor_net_test.cpp).
torch::Tensor conv_norm_train(const torch::Tensor& x, const torch::nn::Conv1dImpl& conv,
                              const torch::nn::GroupNormImpl& norm, const torch::Tensor& residual,
                              bool relu);

}  // namespace jp::models::channels_last
