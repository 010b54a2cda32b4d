// The loss and evaluation side of a collated batch (simpl-spec.md §1.7, §4, §6): future
// ground truth and masks, concatenated over the batch like SceneBatch::actors, plus the frames
// needed to take predictions back to the city frame.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace jp::data {

struct SceneTargets {
  torch::Tensor pos_fut;            // [sum N_a, F, 2] f32 actor frames, m (TRAJS_POS_FUT)
  torch::Tensor ang_fut;            // [sum N_a, F, 2] f32 (cos, sin) of actor-frame heading
  torch::Tensor vel_fut;            // [sum N_a, F, 2] f32 actor frames, m/s
  torch::Tensor has_fut;            // [sum N_a, F] bool: the GT step exists (PAD_FUT != 0)
  torch::Tensor train_mask;         // [sum N_a] bool (TRAIN_MASK)
  torch::Tensor yaw_loss_mask;      // [sum N_a] bool (YAW_LOSS_MASK)
  torch::Tensor actor_ctrs;         // [sum N_a, 2] f32 scene frames, m (TRAJS_CTRS)
  torch::Tensor actor_vecs;         // [sum N_a, 2] f32 scene frames, unit (TRAJS_VECS)
  torch::Tensor orig;               // [B, 2] f32 city frame, m (ORIG)
  torch::Tensor rot;                // [B, 2, 2] f32 (ROT)
  std::vector<int64_t> num_actors;  // per scene N_a
  std::vector<std::vector<int64_t>> scored_actor_indices;  // per scene, scene-local, focal first
  std::vector<std::string> scenario_ids;                   // per scene
  std::vector<std::vector<std::string>> track_ids;         // per scene, actor order

  int64_t batch_size() const { return static_cast<int64_t>(num_actors.size()); }
  // Moves every tensor to `device` (one copy per tensor; non-blocking to a GPU).
  SceneTargets to(const torch::Device& device) const;
};

}  // namespace jp::data
