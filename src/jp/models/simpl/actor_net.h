// ActorNet (simpl-spec.md §2.2): Res1d groups at 4 scales, FPN with k=3 laterals and linear
// x2 upsampling (align_corners=False), an output Res1d, and the last time step.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <vector>

#include "jp/models/layers/conv1d_block.h"
#include "jp/models/layers/res1d.h"
#include "jp/scene/feature_layout.h"

namespace jp::models {

struct ActorNetOptions {
  TORCH_ARG(int64_t, in_channels) = scene::kActorChannels;
  TORCH_ARG(int64_t, hidden_size) = 128;  // d_actor
  TORCH_ARG(int64_t, n_fpn_scale) = 4;    // group widths 2^(5+s)
};

class ActorNetImpl : public torch::nn::Module {
 public:
  explicit ActorNetImpl(const ActorNetOptions& options);

  // actors [N_a, C, L] (L divisible by 2^(n_fpn_scale-1)) -> [N_a, hidden_size]. Runs the
  // channels-last CPU inference kernels (one GEMM per convolution over im2col rows, fused
  // GroupNorm rows; the same maths) when they are enabled and applicable: CPU float32 and no
  // gradient needed. Under autograd, where set_train_kernels(true), the channels-last training
  // kernels (the same maths, see train_kernels_applicable). Otherwise the ATen modules, as the
  // reference.
  torch::Tensor forward(const torch::Tensor& actors);

  // On by default; SimplModel ties it to FusionPath::kFused.
  void set_inference_kernels(bool enabled) { use_kernels_ = enabled; }
  // The training kernels (layers/conv1d_train.h), with the inference kernels enabled. Off by
  // default: they change the rounding of ActorNet's gradients, and with them on, the golden
  // 30-step learning curve on the PyPI LibTorch deviates from the reference by 1.03 % at step 8,
  // past the 1 % the training tests hold it to (0.36 % with the ATen modules; BENCHMARKS.md,
  // "ActorNet in training on the packed kernels").
  void set_train_kernels(bool enabled) { use_train_kernels_ = enabled; }
  bool kernels_applicable(const torch::Tensor& actors) const;
  // Under autograd (a gradient needed): the same maths can run on the channels-last training
  // kernels (layers/conv1d_train.h), where every block takes them.
  bool train_kernels_applicable(const torch::Tensor& actors) const;

  torch::nn::ModuleList groups{nullptr};   // groups.<s> = Sequential(Res1d, Res1d)
  torch::nn::ModuleList lateral{nullptr};  // lateral.<s> = Conv1dBlock(C_s -> hidden)
  Res1d output{nullptr};

 private:
  ActorNetOptions options_;
  std::vector<std::vector<Res1d>> blocks_;  // typed handles of groups
  std::vector<Conv1dBlock> laterals_;
  bool use_kernels_ = true;
  bool use_train_kernels_ = false;

  torch::Tensor forward_kernels(const torch::Tensor& actors);
  torch::Tensor forward_train_kernels(const torch::Tensor& actors);
};
TORCH_MODULE(ActorNet);

}  // namespace jp::models
