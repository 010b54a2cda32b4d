// PointAggregateBlock of LaneNet (simpl-spec.md §2.3).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

#include "jp/models/layers/packed_linear.h"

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
class PointAggregateBlockImpl : public torch::nn::Module, public InferencePacked {
 public:
  explicit PointAggregateBlockImpl(const PointAggregateBlockOptions& options);

  // x: [N_l, P, H] -> [N_l, P, H], or [N_l, H] with aggregate_out. Explicit dims: safe for
  // N_l = 1 (simpl-spec §8B.4).
  torch::Tensor forward(const torch::Tensor& x);

  void train(bool on = true) override;
  // The two halves of fc2's first Linear (its own pack of the whole weight is not used).
  void pack_weights(kernels::KernelIsa isa) override;
  void drop_packs() override { packs_.clear(); }
  int64_t pack_count() const override { return packs_.size(); }

 private:
  // fc2's first Linear weight [H, 2H]: the half applied to the points, or to the pooled row.
  torch::Tensor split_weight(bool pooled) const;

  PointAggregateBlockOptions options_;
  WeightPacks packs_;
  torch::nn::Sequential fc1_{nullptr};
  torch::nn::Sequential fc2_{nullptr};
  torch::nn::LayerNorm norm_{nullptr};
};
TORCH_MODULE(PointAggregateBlock);

}  // namespace jp::models
