// Conv1d block (the ActorNet FPN lateral, simpl-reference.md §2.1): Conv1d (no bias) -> GroupNorm
// [-> ReLU]. Children `conv`, `norm` as in the reference.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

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

class Conv1dBlockImpl : public torch::nn::Module {
 public:
  explicit Conv1dBlockImpl(const Conv1dBlockOptions& options);

  // x: [B, C_in, L] -> [B, C_out, L'] (L' = L for stride 1)
  torch::Tensor forward(const torch::Tensor& x);

 private:
  Conv1dBlockOptions options_;
  torch::nn::Conv1d conv_{nullptr};
  torch::nn::GroupNorm norm_{nullptr};
};
TORCH_MODULE(Conv1dBlock);

}  // namespace jp::models
