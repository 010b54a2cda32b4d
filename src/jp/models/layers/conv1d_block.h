// Conv1d block (the ActorNet FPN lateral, simpl-spec.md §2.1): Conv1d (no bias) -> GroupNorm
// [-> ReLU]. Children `conv`, `norm` as in the reference.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

#include "jp/models/layers/packed_linear.h"

namespace jp::models {

struct Conv1dBlockOptions {
  Conv1dBlockOptions(int64_t in_channels, int64_t out_channels)
      : in_channels_(in_channels), out_channels_(out_channels) {}
  TORCH_ARG(int64_t, in_channels);
  TORCH_ARG(int64_t, out_channels);
  TORCH_ARG(int64_t, kernel_size) = 3;
  TORCH_ARG(int64_t, stride) = 1;
  TORCH_ARG(int64_t, num_groups) = 1;   // GroupNorm groups = gcd(ng, C)
  TORCH_ARG(bool, activation) = false;  // the FPN laterals use act=False
};

class Conv1dBlockImpl : public torch::nn::Module, public InferencePacked {
 public:
  explicit Conv1dBlockImpl(const Conv1dBlockOptions& options);

  // x: [B, C_in, L] -> [B, C_out, L'] (L' = L for stride 1)
  torch::Tensor forward(const torch::Tensor& x);

  // The CPU inference kernels (no autograd, prepared; see channels_last_applicable):
  // x: [B, L, C_in] channels last, contiguous -> [B, L', C_out] channels last.
  torch::Tensor forward_channels_last(const torch::Tensor& x);
  bool channels_last_applicable() const;

  // The channels-last training path (layers/conv1d_train.h): the same maths with autograd, for
  // x [B, L, C_in] contiguous, where train_kernels_take().
  torch::Tensor forward_train_channels_last(const torch::Tensor& x);
  bool train_kernels_take() const;

  void train(bool on = true) override;
  void pack_weights(kernels::KernelIsa isa) override;
  void drop_packs() override { packs_.clear(); }
  int64_t pack_count() const override { return packs_.size(); }

 private:
  Conv1dBlockOptions options_;
  WeightPacks packs_;
  torch::nn::Conv1d conv_{nullptr};
  torch::nn::GroupNorm norm_{nullptr};
};
TORCH_MODULE(Conv1dBlock);

// Building blocks of the channels-last inference path of Conv1dBlock, Res1d and ActorNet (CPU,
// float32, no autograd), with the reference modules' own parameters.
namespace channels_last {

// The conv weight [O, C_in, k] as the GEMM weight [O, C_in k] (a view) that `packs` hold.
torch::Tensor gemm_weight(const torch::nn::Conv1dImpl& conv);

// True for the convolutions and GroupNorms the channels-last kernels compute: conv of kernel 1
// with padding 0 or kernel 3 with padding 1, zero padding, no bias, dilation 1, one group; norm
// with one group and an affine.
bool kernel_geometry(const torch::nn::Conv1dImpl& conv, const torch::nn::GroupNormImpl& norm);

// True when `conv` (kernel 1, or kernel 3 with padding 1; no bias, dilation 1, one group) and the
// GroupNorm `norm` (one group, affine) after it can run on the kernels, with no gradient needed
// and `packs` prepared (WeightPacks::pack(gemm_weight(conv), isa)).
bool applicable(const torch::nn::Conv1dImpl& conv, const torch::nn::GroupNormImpl& norm,
                const WeightPacks& packs);

// conv(x) for x: [B, L, C_in] contiguous -> [B, L', C_out]: one GEMM over im2col rows (kernel 3)
// or over the strided rows of x (kernel 1): the packed kernel with the conv weight's pack in
// `packs`, at::linear where there is none (widths the kernel cannot take, a changed weight).
torch::Tensor conv1d(const torch::Tensor& x, const torch::nn::Conv1dImpl& conv,
                     const WeightPacks& packs);

// The rows of conv(x)'s GEMM for x [B, L, C] contiguous: the im2col rows [B L', 3 C] (kernel 3),
// or the rows of x at the stride [B L', C] (kernel 1; a strided view where the stride divides L).
torch::Tensor conv_rows(const torch::Tensor& x, int64_t kernel, int64_t stride);

// act(norm(x) + residual) in place on x: [B, L, C] contiguous; residual undefined or x's shape.
// With last_step_only the statistics still use all of x, but only the last step is computed and
// returned as a new [B, C] tensor.
torch::Tensor group_norm(torch::Tensor x, const torch::nn::GroupNormImpl& norm,
                         const torch::Tensor& residual, bool relu, bool last_step_only = false);

}  // namespace channels_last

}  // namespace jp::models
