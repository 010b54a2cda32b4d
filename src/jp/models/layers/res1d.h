// Res1d: the residual 1-D conv block of ActorNet (simpl-spec.md §2.1, from LaneGCN).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

#include "jp/models/layers/packed_linear.h"

namespace jp::models {

struct Res1dOptions {
  Res1dOptions(int64_t in_channels, int64_t out_channels)
      : in_channels_(in_channels), out_channels_(out_channels) {}
  TORCH_ARG(int64_t, in_channels);
  TORCH_ARG(int64_t, out_channels);
  TORCH_ARG(int64_t, kernel_size) = 3;
  TORCH_ARG(int64_t, stride) = 1;
  TORCH_ARG(int64_t, num_groups) = 1;  // GroupNorm groups = gcd(ng, C); ActorNet uses ng = 1
  TORCH_ARG(bool, activation) = true;  // final ReLU
};

// conv1 (k, stride s, no bias) -> bn1 = GroupNorm -> ReLU -> conv2 (k) -> bn2, plus the shortcut
// (identity, or `downsample` = [Conv1d k=1 stride s, GroupNorm] when the shape changes), ReLU.
// Children are registered in the reference order conv1, conv2, bn1, bn2, downsample.
class Res1dImpl : public torch::nn::Module, public InferencePacked {
 public:
  explicit Res1dImpl(const Res1dOptions& options);

  // x: [B, C_in, L] -> [B, C_out, floor((L - 1) / stride) + 1]
  torch::Tensor forward(const torch::Tensor& x);

  // The CPU inference kernels (no autograd, prepared; see channels_last_applicable):
  // x: [B, L, C_in] channels last, contiguous -> [B, L', C_out] channels last, or with
  // last_step_only the last step [B, C_out] (the statistics of bn2 still use every step).
  torch::Tensor forward_channels_last(const torch::Tensor& x, bool last_step_only = false);
  bool channels_last_applicable() const;

  // The channels-last training path (layers/conv1d_train.h): the same maths with autograd, for
  // x [B, L, C_in] contiguous -> [B, L', C_out] (every step), where train_kernels_take().
  torch::Tensor forward_train_channels_last(const torch::Tensor& x);
  bool train_kernels_take() const;

  const Res1dOptions& options() const { return options_; }

  void train(bool on = true) override;
  void pack_weights(kernels::KernelIsa isa) override;
  void drop_packs() override { packs_.clear(); }
  int64_t pack_count() const override { return packs_.size(); }

 private:
  Res1dOptions options_;
  WeightPacks packs_;  // conv1, conv2 and the downsample conv
  torch::nn::Conv1d conv1_{nullptr};
  torch::nn::Conv1d conv2_{nullptr};
  torch::nn::GroupNorm bn1_{nullptr};
  torch::nn::GroupNorm bn2_{nullptr};
  torch::nn::Sequential downsample_{nullptr};  // null for the identity shortcut
};
TORCH_MODULE(Res1d);

}  // namespace jp::models
