#include "jp/models/layers/res1d.h"

#include <numeric>

#include "jp/models/layers/conv1d_block.h"
#include "jp/models/layers/conv1d_train.h"

namespace jp::models {

Res1dImpl::Res1dImpl(const Res1dOptions& options) : options_(options) {
  const int64_t cin = options.in_channels();
  const int64_t cout = options.out_channels();
  const int64_t pad = (options.kernel_size() - 1) / 2;
  const int64_t groups = std::gcd(options.num_groups(), cout);
  conv1_ = register_module(
      "conv1", torch::nn::Conv1d(torch::nn::Conv1dOptions(cin, cout, options.kernel_size())
                                     .stride(options.stride())
                                     .padding(pad)
                                     .bias(false)));
  conv2_ = register_module(
      "conv2",
      torch::nn::Conv1d(
          torch::nn::Conv1dOptions(cout, cout, options.kernel_size()).padding(pad).bias(false)));
  bn1_ = register_module("bn1", torch::nn::GroupNorm(torch::nn::GroupNormOptions(groups, cout)));
  bn2_ = register_module("bn2", torch::nn::GroupNorm(torch::nn::GroupNormOptions(groups, cout)));
  if (options.stride() != 1 || cin != cout) {
    downsample_ = register_module(
        "downsample",
        torch::nn::Sequential(
            torch::nn::Conv1d(
                torch::nn::Conv1dOptions(cin, cout, 1).stride(options.stride()).bias(false)),
            torch::nn::GroupNorm(torch::nn::GroupNormOptions(groups, cout))));
  }
}

torch::Tensor Res1dImpl::forward(const torch::Tensor& x) {
  auto out = bn1_(conv1_(x)).relu_();
  out = bn2_(conv2_(out));
  out += downsample_ ? downsample_->forward(x) : x;
  if (options_.activation()) out.relu_();
  return out;
}

torch::Tensor Res1dImpl::forward_channels_last(const torch::Tensor& x, bool last_step_only) {
  auto h = channels_last::group_norm(channels_last::conv1d(x, *conv1_, packs_), *bn1_, {},
                                     /*relu=*/true);
  h = channels_last::conv1d(h, *conv2_, packs_);
  torch::Tensor shortcut = x;
  if (downsample_) {
    shortcut = channels_last::group_norm(
        channels_last::conv1d(x, *(*downsample_)[0]->as<torch::nn::Conv1d>(), packs_),
        *(*downsample_)[1]->as<torch::nn::GroupNorm>(), {}, /*relu=*/false);
  }
  return channels_last::group_norm(h, *bn2_, shortcut, options_.activation(), last_step_only);
}

torch::Tensor Res1dImpl::forward_train_channels_last(const torch::Tensor& x) {
  const auto h = channels_last::conv_norm_train(x, *conv1_, *bn1_, {}, /*relu=*/true);
  torch::Tensor shortcut = x;
  if (downsample_) {
    shortcut = channels_last::conv_norm_train(x, *(*downsample_)[0]->as<torch::nn::Conv1d>(),
                                              *(*downsample_)[1]->as<torch::nn::GroupNorm>(), {},
                                              /*relu=*/false);
  }
  return channels_last::conv_norm_train(h, *conv2_, *bn2_, shortcut, options_.activation());
}

bool Res1dImpl::train_kernels_take() const {
  if (!channels_last::train_kernels_take(*conv1_, *bn1_) ||
      !channels_last::train_kernels_take(*conv2_, *bn2_)) {
    return false;
  }
  if (!downsample_) return true;
  const auto* conv = (*downsample_)[0]->as<torch::nn::Conv1d>();
  const auto* norm = (*downsample_)[1]->as<torch::nn::GroupNorm>();
  return conv != nullptr && norm != nullptr && channels_last::train_kernels_take(*conv, *norm);
}

bool Res1dImpl::channels_last_applicable() const {
  if (!channels_last::applicable(*conv1_, *bn1_, packs_) ||
      !channels_last::applicable(*conv2_, *bn2_, packs_)) {
    return false;
  }
  if (!downsample_) return true;
  const auto* conv = (*downsample_)[0]->as<torch::nn::Conv1d>();
  const auto* norm = (*downsample_)[1]->as<torch::nn::GroupNorm>();
  return conv != nullptr && norm != nullptr && channels_last::applicable(*conv, *norm, packs_);
}

void Res1dImpl::train(bool on) {
  if (on) packs_.clear();
  torch::nn::Module::train(on);
}

void Res1dImpl::pack_weights(kernels::KernelIsa isa) {
  packs_.pack(channels_last::gemm_weight(*conv1_), isa);
  packs_.pack(channels_last::gemm_weight(*conv2_), isa);
  if (downsample_) {
    if (const auto* conv = (*downsample_)[0]->as<torch::nn::Conv1d>()) {
      packs_.pack(channels_last::gemm_weight(*conv), isa);
    }
  }
}

}  // namespace jp::models
