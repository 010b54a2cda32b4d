// What every trajectory decoder returns: K modes per actor, in each actor's own frame.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <vector>

namespace jp::models {

// Concatenated over the scenes of a batch (rows follow SceneBatch::actors); scene(b) narrows.
struct ModelOutput {
  torch::Tensor probs;           // [sum N_a, K] f32, softmax over modes (sums to 1 per actor)
  torch::Tensor trajectories;    // [sum N_a, K, T, 2] f32, actor frame, m; step k at t0 + 0.1 s·k
  torch::Tensor velocities;      // [sum N_a, K, T, 2] f32, actor frame, dP/ds / (T·dt): m/s·59/60
                                 //   (simpl-reference §8B.3); undefined if the decoder has none
  torch::Tensor control_points;  // [sum N_a, K, P, 2] f32, actor frame, m, P = Bezier order + 1;
                                 //   undefined for decoders without a Bezier head
  std::vector<int64_t> num_actors;  // per scene N_a

  int64_t batch_size() const { return static_cast<int64_t>(num_actors.size()); }
  // First row of scene b.
  int64_t actor_offset(int64_t scene_idx) const;
  // The rows of scene b (views, no copy).
  ModelOutput scene(int64_t scene_idx) const;
};

}  // namespace jp::models
