#include "jp/data/scene_tensors.h"

#include <cstring>

#include "jp/data/tensor_util.h"

namespace jp::data {

SceneTensors to_scene_tensors(const scene::SimplScene& s) {
  using namespace scene;
  const int64_t na = s.num_actors, nl = s.num_lanes;
  const int64_t T = s.num_steps, F = s.num_future_steps, obs = s.obs_steps;
  SceneTensors out;
  out.scenario_id = s.scenario_id;
  out.city = s.city;
  out.has_future = s.has_future;
  out.track_ids = s.track_ids;
  out.buckets = s.buckets;
  out.categories = s.categories;
  out.object_types = s.object_types;
  out.scored_actor_indices = s.scored_actor_indices;
  out.orig = tensor_from(s.orig_W.data(), {2});
  out.rot = tensor_from(s.rot_W.data(), {2, 2});
  out.actor_ctrs = tensor_from(s.actor_ctrs_S, {na, 2});
  out.actor_vecs = tensor_from(s.actor_vecs_S, {na, 2});
  out.lane_ctrs = tensor_from(s.lane_ctrs_S, {nl, 2});
  out.lane_vecs = tensor_from(s.lane_vecs_S, {nl, 2});
  out.actors = tensor_from(s.actor_features, {na, kActorChannels, s.num_history_steps});
  out.lanes = tensor_from(s.lane_features, {nl, s.lane_nodes, kLaneChannels});
  out.pos_fut = steps_tensor(s.pos_A.data(), na, T, 2, obs, T);
  out.ang_fut = steps_tensor(s.ang_cs_A.data(), na, T, 2, obs, T);
  out.vel_fut = steps_tensor(s.vel_A.data(), na, T, 2, obs, T);
  out.pad_fut = steps_tensor(s.has_flags.data(), na, T, 1, obs, T).view({na, F});
  out.train_mask = bool_tensor_from(s.train_mask);
  out.yaw_loss_mask = bool_tensor_from(s.yaw_loss_mask);
  out.lane_token_segment = tensor_from(s.lane_token_segment, {nl});
  return out;
}

}  // namespace jp::data
