// The model input for a batch of SIMPL scenes (simpl-spec.md §1.10), as the reference
// collate_fn builds it: actors and lane tokens of all scenes concatenated, plus per-scene RPE.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <vector>

namespace jp::data {

struct SceneBatch {
  torch::Tensor actors;  // [sum N_a, kActorChannels=14, kActorSteps=48] f32, actor frames
  torch::Tensor lanes;   // [sum N_l, kLaneNodes=10, kLaneChannels=16] f32, lane-token frames
  std::vector<torch::Tensor> rpe;   // per scene [5, N_a + N_l, N_a + N_l] f32 (actors first)
  std::vector<int64_t> num_actors;  // per scene N_a (consecutive rows of `actors`)
  std::vector<int64_t> num_lanes;   // per scene N_l (consecutive rows of `lanes`)

  int64_t batch_size() const { return static_cast<int64_t>(num_actors.size()); }
  // Moves every tensor to `device` (one copy per tensor; non-blocking to a GPU).
  SceneBatch to(const torch::Device& device) const;
};

}  // namespace jp::data
