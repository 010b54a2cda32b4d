// LaneNet (simpl-spec.md §2.3): per-node projection and two PointAggregateBlocks.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

#include "jp/models/layers/point_aggregate_block.h"
#include "jp/scene/feature_layout.h"

namespace jp::models {

struct LaneNetOptions {
  TORCH_ARG(int64_t, in_channels) = scene::kLaneChannels;
  TORCH_ARG(int64_t, hidden_size) = 128;  // d_lane
};

class LaneNetImpl : public torch::nn::Module {
 public:
  explicit LaneNetImpl(const LaneNetOptions& options);

  // lanes [N_l, P, C] -> [N_l, hidden_size]
  torch::Tensor forward(const torch::Tensor& lanes);

  torch::nn::Sequential proj{nullptr};
  PointAggregateBlock aggre1{nullptr};
  PointAggregateBlock aggre2{nullptr};

 private:
  LaneNetOptions options_;
};
TORCH_MODULE(LaneNet);

}  // namespace jp::models
