// PointAggregateBlock of LaneNet (simpl-spec.md §2.3).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

namespace jp::models {

struct PointAggregateBlockOptions {
  explicit PointAggregateBlockOptions(int64_t hidden_size) : hidden_size_(hidden_size) {}
  TORCH_ARG(int64_t, hidden_size);
  TORCH_ARG(bool, aggregate_out) = false;  // the reference's `aggre_out`: max-pool the points
};

// h = fc1(x); z = [h ; max_p h]; out = norm(x + fc2(z)); optionally max over the points.
// fc2's first Linear is applied split (points and pooled halves), which is the same maths.
// fc1 = (Linear, LN, ReLU) x 2; fc2 = Linear(2H, H), LN, ReLU, Linear(H, H), LN, ReLU.
// Registered fc1, fc2, norm (the reference's state_dict order).
class PointAggregateBlockImpl : public torch::nn::Module {
 public:
  explicit PointAggregateBlockImpl(const PointAggregateBlockOptions& options);

  // x: [N_l, P, H] -> [N_l, P, H], or [N_l, H] with aggregate_out. Explicit dims: safe for
  // N_l = 1 (simpl-spec §8B.4).
  torch::Tensor forward(const torch::Tensor& x);

 private:
  PointAggregateBlockOptions options_;
  torch::nn::Sequential fc1_{nullptr};
  torch::nn::Sequential fc2_{nullptr};
  torch::nn::LayerNorm norm_{nullptr};
};
TORCH_MODULE(PointAggregateBlock);

}  // namespace jp::models
