#include "jp/models/simpl/lane_net.h"

#include "jp/core/check.h"
#include "jp/models/layers/mlp.h"

namespace jp::models {

LaneNetImpl::LaneNetImpl(const LaneNetOptions& options) : options_(options) {
  proj = register_module("proj", make_mlp({options.in_channels(), options.hidden_size()}));
  aggre1 = register_module("aggre1", PointAggregateBlock(PointAggregateBlockOptions(
                                         options.hidden_size())
                                         .aggregate_out(false)));
  aggre2 = register_module("aggre2", PointAggregateBlock(PointAggregateBlockOptions(
                                         options.hidden_size())
                                         .aggregate_out(true)));
}

torch::Tensor LaneNetImpl::forward(const torch::Tensor& lanes) {
  JP_CHECK(lanes.dim() == 3 && lanes.size(2) == options_.in_channels(),
           "LaneNet: lanes must be [N_l, P, ", options_.in_channels(), "], got ", lanes.sizes());
  return aggre2(aggre1(mlp_forward(proj, lanes)));
}

}  // namespace jp::models
