// One SIMPL scene as tensors: what the reference's AV2Dataset.__getitem__ and collate_fn give
// per sample (simpl-spec.md §1.7, §1.10), restricted to what the model, the loss and the
// evaluation consume. The obs-side trajectory arrays live inside `actors` (ACTORS). The RPE is not
// kept: collate derives it from the token centres and headings, as the reference's collate does.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "jp/av2/types.h"
#include "jp/scene/simpl_scene.h"

namespace jp::data {

struct SceneTensors {
  std::string scenario_id;
  std::string city;
  bool has_future = true;                      // false: test split (F = 0)
  std::vector<std::string> track_ids;          // [N_a] actor order (TRAJS_TID)
  std::vector<scene::ActorBucket> buckets;     // [N_a] TRAJS_CAT
  std::vector<av2::TrackCategory> categories;  // [N_a] AV2 object_category
  std::vector<av2::ObjectType> object_types;   // [N_a]
  std::vector<int64_t> scored_actor_indices;   // actors of category 2/3, focal (0) first

  torch::Tensor orig;           // [2] f32 city frame, m (ORIG): scene frame origin
  torch::Tensor rot;            // [2, 2] f32 (ROT): p_S = (p_W - orig) . rot
  torch::Tensor actor_ctrs;     // [N_a, 2] f32 scene frame, m (TRAJS_CTRS)
  torch::Tensor actor_vecs;     // [N_a, 2] f32 scene frame, unit (cos, sin) (TRAJS_VECS)
  torch::Tensor lane_ctrs;      // [N_l, 2] f32 scene frame, m
  torch::Tensor lane_vecs;      // [N_l, 2] f32 scene frame, unit
  torch::Tensor actors;         // [N_a, kActorChannels, H] f32 actor frames (ACTORS)
  torch::Tensor lanes;          // [N_l, P, kLaneChannels] f32 lane-token frames (LANES)
  torch::Tensor pos_fut;        // [N_a, F, 2] f32 actor frames, m (TRAJS_POS_FUT)
  torch::Tensor ang_fut;        // [N_a, F, 2] f32 (cos, sin) of actor-frame heading (TRAJS_ANG_FUT)
  torch::Tensor vel_fut;        // [N_a, F, 2] f32 actor frames, m/s (TRAJS_VEL_FUT)
  torch::Tensor pad_fut;        // [N_a, F] i16 1 where the future state exists (PAD_FUT)
  torch::Tensor train_mask;     // [N_a] bool (TRAIN_MASK)
  torch::Tensor yaw_loss_mask;  // [N_a] bool (YAW_LOSS_MASK)
  torch::Tensor lane_token_segment;  // [N_l] i64 index of each token's lane segment (JSON order)

  int64_t num_actors() const { return static_cast<int64_t>(track_ids.size()); }
  int64_t num_lanes() const { return lanes.defined() ? lanes.size(0) : 0; }
  int64_t num_tokens() const { return num_actors() + num_lanes(); }
};

// Copies the scene's buffers into fresh CPU tensors (one allocation + memcpy per tensor).
SceneTensors to_scene_tensors(const scene::SimplScene& scene);

}  // namespace jp::data
