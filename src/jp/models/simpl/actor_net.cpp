#include "jp/models/simpl/actor_net.h"

#include <ATen/ATen.h>
#include <torch/autograd.h>
#include <torch/nn/modules/container/sequential.h>

#include "jp/core/check.h"
#include "jp/models/layers/conv1d_kernels.h"
#include "jp/models/precision.h"

namespace jp::models {

ActorNetImpl::ActorNetImpl(const ActorNetOptions& options) : options_(options) {
  groups = register_module("groups", torch::nn::ModuleList());
  lateral = register_module("lateral", torch::nn::ModuleList());
  std::vector<int64_t> widths;
  for (int64_t s = 0; s < options.n_fpn_scale(); ++s) widths.push_back(int64_t{1} << (5 + s));
  int64_t in = options.in_channels();
  for (size_t s = 0; s < widths.size(); ++s) {
    const int64_t stride = s == 0 ? 1 : 2;
    Res1d first(Res1dOptions(in, widths[s]).stride(stride));
    Res1d second(Res1dOptions(widths[s], widths[s]));
    groups->push_back(torch::nn::Sequential(first, second));
    blocks_.push_back({first, second});
    in = widths[s];
  }
  for (int64_t width : widths) {
    Conv1dBlock block(Conv1dBlockOptions(width, options.hidden_size()));
    lateral->push_back(block);
    laterals_.push_back(block);
  }
  output = register_module(
      "output", Res1d(Res1dOptions(options.hidden_size(), options.hidden_size())));
}

torch::Tensor ActorNetImpl::forward(const torch::Tensor& actors) {
  JP_CHECK(actors.dim() == 3 && actors.size(1) == options_.in_channels(),
           "ActorNet: actors must be [N_a, ", options_.in_channels(), ", L], got ",
           actors.sizes());
  if (use_kernels_ && kernels_applicable(actors)) return forward_kernels(actors);
  if (use_kernels_ && use_train_kernels_ && train_kernels_applicable(actors)) {
    return forward_train_kernels(actors);
  }
  std::vector<torch::Tensor> scales;
  auto out = actors;
  for (auto& group : blocks_) {
    for (auto& block : group) out = block(out);
    scales.push_back(out);
  }
  out = laterals_.back()(scales.back());
  for (int64_t s = static_cast<int64_t>(scales.size()) - 2; s >= 0; --s) {
    // F.interpolate(scale_factor=2, mode='linear', align_corners=False): the output length is
    // exactly twice the input, so the size-derived scale 0.5 equals the reference's.
    const int64_t target = scales[static_cast<size_t>(s)].size(2);
    JP_CHECK(target == 2 * out.size(2), "ActorNet: FPN length mismatch (", target, " vs 2 x ",
             out.size(2), "); the history length must be divisible by 2^(n_fpn_scale-1)");
    out = at::upsample_linear1d(out, {target}, /*align_corners=*/false);
    out += laterals_[static_cast<size_t>(s)](scales[static_cast<size_t>(s)]);
  }
  out = output(out);
  return out.select(2, out.size(2) - 1);  // last time step, [N_a, hidden]
}

bool ActorNetImpl::kernels_applicable(const torch::Tensor& actors) const {
  if (!actors.device().is_cpu() || actors.scalar_type() != torch::kFloat) return false;
  if (torch::GradMode::is_enabled() && actors.requires_grad()) return false;
  for (const auto& group : blocks_) {
    for (const auto& block : group) {
      if (!block->channels_last_applicable()) return false;
    }
  }
  for (const auto& block : laterals_) {
    if (!block->channels_last_applicable()) return false;
  }
  return output->channels_last_applicable();
}

bool ActorNetImpl::train_kernels_applicable(const torch::Tensor& actors) const {
  if (!actors.device().is_cpu() || actors.scalar_type() != torch::kFloat ||
      !torch::GradMode::is_enabled() || autocast_active(actors.device())) {
    return false;
  }
  bool grad = actors.requires_grad();
  for (const auto& p : parameters()) grad = grad || p.requires_grad();
  if (!grad) return false;
  for (const auto& group : blocks_) {
    for (const auto& block : group) {
      if (!block->train_kernels_take()) return false;
    }
  }
  for (const auto& block : laterals_) {
    if (!block->train_kernels_take()) return false;
  }
  return output->train_kernels_take();
}

// The same computation as forward() in [N_a, L, C] layout, where each convolution is one GEMM.
torch::Tensor ActorNetImpl::forward_kernels(const torch::Tensor& actors) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> scales;
  auto out = actors.transpose(1, 2).contiguous();  // [N_a, L, C]
  for (auto& group : blocks_) {
    for (auto& block : group) out = block->forward_channels_last(out);
    scales.push_back(out);
  }
  out = laterals_.back()->forward_channels_last(scales.back());
  for (int64_t s = static_cast<int64_t>(scales.size()) - 2; s >= 0; --s) {
    auto lateral = laterals_[static_cast<size_t>(s)]->forward_channels_last(
        scales[static_cast<size_t>(s)]);
    JP_CHECK(lateral.size(1) == 2 * out.size(1), "ActorNet: FPN length mismatch (",
             lateral.size(1), " vs 2 x ", out.size(1),
             "); the history length must be divisible by 2^(n_fpn_scale-1)");
    // upsample(out) + lateral, as lateral += upsample(out) (the same sum).
    kernels::add_upsampled2(out.data_ptr<float>(), lateral.data_ptr<float>(), out.size(0),
                            out.size(1), out.size(2));
    out = lateral;
  }
  return output->forward_channels_last(out, /*last_step_only=*/true);  // [N_a, hidden]
}

// forward_kernels' computation under autograd (layers/conv1d_train.h): each Conv1d -> GroupNorm
// (-> + shortcut) (-> ReLU) one node on our kernels; the FPN's upsampling and the last step's
// selection ATen's.
torch::Tensor ActorNetImpl::forward_train_kernels(const torch::Tensor& actors) {
  std::vector<torch::Tensor> scales;
  auto out = actors.transpose(1, 2).contiguous();  // [N_a, L, C]
  for (auto& group : blocks_) {
    for (auto& block : group) out = block->forward_train_channels_last(out);
    scales.push_back(out);
  }
  out = laterals_.back()->forward_train_channels_last(scales.back());
  for (int64_t s = static_cast<int64_t>(scales.size()) - 2; s >= 0; --s) {
    const auto& scale = scales[static_cast<size_t>(s)];
    JP_CHECK(scale.size(1) == 2 * out.size(1), "ActorNet: FPN length mismatch (", scale.size(1),
             " vs 2 x ", out.size(1),
             "); the history length must be divisible by 2^(n_fpn_scale-1)");
    const auto up =
        at::upsample_linear1d(out.transpose(1, 2), {scale.size(1)}, /*align_corners=*/false);
    out = (laterals_[static_cast<size_t>(s)]->forward_train_channels_last(scale) +
           up.transpose(1, 2))
              .contiguous();
  }
  out = output->forward_train_channels_last(out);
  return out.select(1, out.size(1) - 1);  // last time step, [N_a, hidden]
}

}  // namespace jp::models
