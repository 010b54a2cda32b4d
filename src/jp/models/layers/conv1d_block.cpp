#include "jp/models/layers/conv1d_block.h"

#include <numeric>

namespace jp::models {

Conv1dBlockImpl::Conv1dBlockImpl(const Conv1dBlockOptions& options) : options_(options) {
  const int64_t cout = options.out_channels();
  conv_ = register_module(
      "conv",
      torch::nn::Conv1d(
          torch::nn::Conv1dOptions(options.in_channels(), cout, options.kernel_size())
              .stride(options.stride())
              .padding((options.kernel_size() - 1) / 2)
              .bias(false)));
  norm_ = register_module(
      "norm", torch::nn::GroupNorm(
                  torch::nn::GroupNormOptions(std::gcd(options.num_groups(), cout), cout)));
}

torch::Tensor Conv1dBlockImpl::forward(const torch::Tensor& x) {
  auto out = norm_(conv_(x));
  if (options_.activation()) out.relu_();
  return out;
}

}  // namespace jp::models
