#include "jp/data/pt_export.h"

#include <torch/serialize.h>

#include <map>
#include <nlohmann/json.hpp>

#include "jp/core/file_util.h"
#include "jp/data/tensor_util.h"
#include "jp/scene/feature_layout.h"

namespace jp::data {

std::vector<std::pair<std::string, torch::Tensor>> reference_tensors(const scene::SimplScene& s) {
  using namespace scene;
  const int64_t na = s.num_actors, nl = s.num_lanes, n = s.num_tokens();
  const int64_t T = s.num_steps, obs = s.obs_steps, P = s.lane_nodes;
  const int64_t S = static_cast<int64_t>(s.map_lane_ids.size());
  std::vector<std::pair<std::string, torch::Tensor>> out;
  const auto add = [&](const char* key, torch::Tensor t) { out.emplace_back(key, std::move(t)); };
  // 1a/1b: the preprocessing pickle.
  add("raw_trajs_pos", tensor_from(s.raw_pos_W, {na, T, 2}));
  add("raw_trajs_ang", tensor_from(s.raw_ang_W, {na, T}));
  add("raw_trajs_vel", tensor_from(s.raw_vel_W, {na, T, 2}));
  add("orig", tensor_from(s.orig_W.data(), {2}));
  add("rot", tensor_from(s.rot_W.data(), {2, 2}));
  add("trajs_pos", tensor_from(s.pos_A, {na, T, 2}));
  add("trajs_ang", tensor_from(s.ang_A, {na, T}));
  add("trajs_vel", tensor_from(s.vel_A, {na, T, 2}));
  add("trajs_ctrs", tensor_from(s.actor_ctrs_S, {na, 2}));
  add("trajs_vecs", tensor_from(s.actor_vecs_S, {na, 2}));
  add("trajs_type", tensor_from(s.actor_type, {na, T, kNumActorTypes}));
  add("has_flags", tensor_from(s.has_flags, {na, T}));
  add("node_ctrs", tensor_from(s.node_ctrs_L, {nl, P, 2}));
  add("node_vecs", tensor_from(s.node_vecs_L, {nl, P, 2}));
  add("lane_ctrs", tensor_from(s.lane_ctrs_S, {nl, 2}));
  add("lane_vecs", tensor_from(s.lane_vecs_S, {nl, 2}));
  add("lane_type", tensor_from(s.lane_type, {nl, P, kNumLaneTypes}));
  add("intersect", tensor_from(s.intersect, {nl, P}));
  add("cross_left", tensor_from(s.cross_left, {nl, P, kNumMarkClasses}));
  add("cross_right", tensor_from(s.cross_right, {nl, P, kNumMarkClasses}));
  add("left", tensor_from(s.has_left, {nl, P}));
  add("right", tensor_from(s.has_right, {nl, P}));
  add("num_nodes", torch::scalar_tensor(nl * P, torch::kInt64));
  add("num_lanes", torch::scalar_tensor(nl, torch::kInt64));
  // 1c: map.
  add("map_lane_ids", tensor_from(s.map_lane_ids, {S}));
  add("lane_token_segment", tensor_from(s.lane_token_segment, {nl}));
  // 2: dataset __getitem__.
  add("TRAJS_POS_OBS", steps_tensor(s.pos_A.data(), na, T, 2, 0, obs));
  add("TRAJS_ANG_OBS", steps_tensor(s.ang_cs_A.data(), na, T, 2, 0, obs));
  add("TRAJS_VEL_OBS", steps_tensor(s.vel_A.data(), na, T, 2, 0, obs));
  add("TRAJS_TYPE", steps_tensor(s.actor_type.data(), na, T, kNumActorTypes, 0, obs));
  add("PAD_OBS", steps_tensor(s.has_flags.data(), na, T, 1, 0, obs).view({na, obs}));
  add("TRAJS_POS_FUT", steps_tensor(s.pos_A.data(), na, T, 2, obs, T));
  add("TRAJS_ANG_FUT", steps_tensor(s.ang_cs_A.data(), na, T, 2, obs, T));
  add("TRAJS_VEL_FUT", steps_tensor(s.vel_A.data(), na, T, 2, obs, T));
  add("PAD_FUT", steps_tensor(s.has_flags.data(), na, T, 1, obs, T).view({na, T - obs}));
  add("TRAJS_CTRS", tensor_from(s.actor_ctrs_S, {na, 2}));
  add("TRAJS_VECS", tensor_from(s.actor_vecs_S, {na, 2}));
  add("TRAIN_MASK", bool_tensor_from(s.train_mask));
  add("YAW_LOSS_MASK", bool_tensor_from(s.yaw_loss_mask));
  add("RPE", tensor_from(s.rpe, {kRpeChannels, n, n}));
  // 3: collate.
  add("ACTORS", tensor_from(s.actor_features, {na, kActorChannels, s.num_history_steps}));
  add("ACTOR_IDCS", torch::arange(na, torch::kInt64));
  add("LANES", tensor_from(s.lane_features, {nl, P, kLaneChannels}));
  add("LANE_IDCS", torch::arange(nl, torch::kInt64));
  add("scored_actor_indices",
      tensor_from(s.scored_actor_indices, {static_cast<int64_t>(s.scored_actor_indices.size())}));
  return out;
}

std::vector<char> encode_pt(const std::vector<std::pair<std::string, torch::Tensor>>& tensors) {
  c10::Dict<std::string, torch::Tensor> dict;
  for (const auto& [key, tensor] : tensors) dict.insert(key, tensor);
  return torch::pickle_save(c10::IValue(dict));
}

std::string scene_json(const scene::SimplScene& s) {
  nlohmann::ordered_json j;
  j["scenario_id"] = s.scenario_id;
  j["split"] = s.has_future ? "train/val" : "test";
  j["preprocess_mode"] = s.has_future ? "val" : "test";  // train and val preprocess identically
  j["city"] = s.city;
  j["focal_track_id"] = s.track_ids.empty() ? std::string() : s.track_ids[0];
  j["n_actors"] = s.num_actors;
  j["n_lanes"] = s.num_lanes;
  j["n_lane_segments"] = s.map_lane_ids.size();
  j["n_tokens"] = s.num_tokens();
  j["n_tracks_in_parquet"] = s.num_parquet_tracks;
  j["track_ids"] = s.track_ids;
  std::vector<std::string> buckets, types, scored_ids;
  std::vector<int> categories;
  for (int a = 0; a < s.num_actors; ++a) {
    buckets.emplace_back(scene::to_string(s.buckets[a]));
    categories.push_back(static_cast<int>(s.categories[a]));
    types.emplace_back(av2::to_string(s.object_types[a]));
  }
  for (const int64_t index : s.scored_actor_indices) scored_ids.push_back(s.track_ids[index]);
  j["trajs_cat"] = buckets;
  j["object_category"] = categories;
  j["object_type"] = types;
  j["scored_actor_indices"] = s.scored_actor_indices;
  j["scored_track_ids"] = scored_ids;
  nlohmann::ordered_json dropped;
  dropped["future_only"] = nlohmann::ordered_json::array();
  dropped["not_observed_at_49"] = nlohmann::ordered_json::array();
  dropped["far_from_map"] = nlohmann::ordered_json::array();
  for (const auto& track : s.dropped_tracks) {
    dropped[std::string(scene::to_string(track.reason))].push_back(track.track_id);
  }
  j["dropped_tracks"] = dropped;
  j["num_degenerate_lane_tokens"] = s.num_degenerate_lane_tokens;
  return j.dump(1) + "\n";
}

Status export_scene_files(const scene::SimplScene& scene, const std::filesystem::path& out_dir,
                          const std::vector<std::pair<std::string, torch::Tensor>>& extra) {
  auto tensors = reference_tensors(scene);
  tensors.insert(tensors.end(), extra.begin(), extra.end());
  const std::vector<char> bytes = encode_pt(tensors);
  JP_RETURN_IF_ERROR(write_file_atomic(
      out_dir / (scene.scenario_id + ".pt"),
      std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size())));
  return write_file_atomic(out_dir / (scene.scenario_id + ".json"), scene_json(scene));
}

}  // namespace jp::data
