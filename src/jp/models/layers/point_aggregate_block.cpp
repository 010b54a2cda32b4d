#include "jp/models/layers/point_aggregate_block.h"

#include <ATen/ATen.h>
#include <torch/nn/modules/linear.h>

#include "jp/models/layers/mlp.h"
#include "jp/models/layers/packed_linear.h"

namespace jp::models {

PointAggregateBlockImpl::PointAggregateBlockImpl(const PointAggregateBlockOptions& options)
    : options_(options) {
  const int64_t hidden = options.hidden_size();
  fc1_ = register_module("fc1", make_mlp({hidden, hidden, hidden}));
  fc2_ = register_module("fc2", make_mlp({2 * hidden, hidden, hidden}));
  norm_ = register_module("norm",
                          torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden}).eps(1e-5)));
}

torch::Tensor PointAggregateBlockImpl::forward(const torch::Tensor& x) {
  auto h = mlp_forward(fc1_, x);                                  // [N_l, P, H]
  auto pooled = std::get<0>(h.max(/*dim=*/1, /*keepdim=*/true));  // [N_l, 1, H]
  // fc2's first Linear of cat([h, pooled]) = W_h h + (W_p pooled + b): the pooled half is the
  // same for the P points of a lane, so it is computed once per lane (architecture.md §4; the
  // [N_l, P, 2H] concatenation of the reference is never built).
  const auto& first = fc2_[0]->as<torch::nn::Linear>();
  const auto w_points = split_weight(false), w_pooled = split_weight(true);
  auto y = packed_linear(h, w_points, {}, packs_.find(w_points)) +
           packed_linear(pooled, w_pooled, first->bias, packs_.find(w_pooled));
  y = mlp_forward(fc2_, y, 1);
  auto out = norm_(x + y);
  if (options_.aggregate_out()) return std::get<0>(out.max(/*dim=*/1));  // [N_l, H]
  return out;
}

torch::Tensor PointAggregateBlockImpl::split_weight(bool pooled) const {
  const int64_t hidden = options_.hidden_size();
  return fc2_->ptr(0)->as<torch::nn::Linear>()->weight.narrow(1, pooled ? hidden : 0, hidden);
}

void PointAggregateBlockImpl::train(bool on) {
  if (on) packs_.clear();
  torch::nn::Module::train(on);
}

void PointAggregateBlockImpl::pack_weights(kernels::KernelIsa isa) {
  packs_.pack(split_weight(false), isa);
  packs_.pack(split_weight(true), isa);
}

}  // namespace jp::models
