// What the SIMPL encoder (ActorNet + LaneNet + FusionNet) hands to a trajectory decoder.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <vector>

namespace jp::models {

struct EncoderOutput {
  torch::Tensor actors;  // [sum N_a, D] f32, fused actor tokens (scene-frame-free, per actor)
  torch::Tensor lanes;   // [sum N_l, D] f32, fused lane tokens; undefined unless requested
  std::vector<int64_t> num_actors;  // per scene N_a
  std::vector<int64_t> num_lanes;   // per scene N_l
};

}  // namespace jp::models
