// Export of a scene in the golden file layout (../shared/golden/README.md): <id>.pt is a plain
// {name: tensor} dict in torch's zip format (torch.load and torch::pickle_load read it) with the
// reference's key names at every preprocessing stage; <id>.json has the ids and categories.
#pragma once

#include <torch/types.h>

#include <filesystem>
#include <string>
#include <vector>

#include "jp/core/status.h"
#include "jp/scene/simpl_scene.h"

namespace jp::data {

// The keys, in golden order: raw_trajs_*, orig, rot, trajs_*, has_flags, node_*, lane_*,
// lane_type .. right, num_nodes, num_lanes, map_lane_ids, lane_token_segment, TRAJS_*_OBS,
// PAD_OBS, TRAJS_*_FUT, PAD_FUT, TRAJS_CTRS, TRAJS_VECS, TRAIN_MASK, YAW_LOSS_MASK, RPE, ACTORS,
// ACTOR_IDCS, LANES, LANE_IDCS, scored_actor_indices. Dtypes as the reference's.
std::vector<std::pair<std::string, torch::Tensor>> reference_tensors(
    const scene::SimplScene& scene);

// Extra named tensors (e.g. model outputs) are appended after the scene keys.
std::vector<char> encode_pt(const std::vector<std::pair<std::string, torch::Tensor>>& tensors);

// <id>.json: scenario_id, split, city, focal_track_id, counts, track_ids, trajs_cat,
// object_category, object_type, scored_actor_indices, scored_track_ids, dropped_tracks by reason.
std::string scene_json(const scene::SimplScene& scene);

// Writes <out_dir>/<id>.pt and <out_dir>/<id>.json atomically.
Status export_scene_files(const scene::SimplScene& scene, const std::filesystem::path& out_dir,
                          const std::vector<std::pair<std::string, torch::Tensor>>& extra = {});

}  // namespace jp::data
