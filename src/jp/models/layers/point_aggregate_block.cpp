#include "jp/models/layers/point_aggregate_block.h"

#include "jp/models/layers/mlp.h"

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
  auto h = fc1_->forward(x);                                   // [N_l, P, H]
  auto pooled = std::get<0>(h.max(/*dim=*/1, /*keepdim=*/true));  // [N_l, 1, H]
  auto z = torch::cat({h, pooled.expand_as(h)}, /*dim=*/-1);     // [N_l, P, 2H]
  auto out = norm_(x + fc2_->forward(z));
  if (options_.aggregate_out()) return std::get<0>(out.max(/*dim=*/1));  // [N_l, H]
  return out;
}

}  // namespace jp::models
