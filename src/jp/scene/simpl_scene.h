// One SIMPL AV2 scene, exactly as the reference builds it (simpl-spec.md §1): the actor
// selection and order, the per-actor arrays at every stage, the lane tokens, the model inputs
// (actor and lane feature blocks), the RPE, the training masks and the future targets.
//
// Layout: flat row-major std::vector buffers with the shapes in the trailing comments; the
// channel offsets are in feature_layout.h. Frames: `_W` city, `_S` scene (focal agent at the last
// observed step), `_A` actor-local, `_L` lane-token-local. T = num_steps (obs + pred with future,
// obs without), F = num_future_steps (pred or 0), H = num_history_steps (obs - 2), P = lane_nodes.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "jp/av2/scenario.h"
#include "jp/av2/static_map.h"
#include "jp/core/status.h"
#include "jp/scene/feature_layout.h"
#include "jp/scene/scene_options.h"

namespace jp::scene {

// The reference's track bucket (`trajs_cat`): focal, av, score, unscore, frag.
enum class ActorBucket : uint8_t { kFocal, kAv, kScored, kUnscored, kFragment };
std::string_view to_string(ActorBucket bucket);  // "focal", "av", "score", "unscore", "frag"

// Why a parquet track is not an actor (the reference's `continue`s, in the order it tests them).
enum class DropReason : uint8_t {
  kNoBucket,          // category FOCAL_TRACK but not the focal id: the reference never lists it
  kFutureOnly,        // first state after the last observed step
  kNotObservedAtNow,  // no state at the last observed step (49)
  kFarFromMap,        // unscored/fragment track > far_from_map_dist_m from every centerline point
};
// "no_bucket", "future_only", "not_observed_at_49", "far_from_map" (golden json names).
std::string_view to_string(DropReason reason);

struct DroppedTrack {
  std::string track_id;
  DropReason reason = DropReason::kFutureOnly;
};

struct SimplScene {
  // ---- identity and dimensions ----
  std::string scenario_id;
  std::string city;
  bool has_future = true;  // train/val time axis (false: test split)
  int obs_steps = kDefaultObsSteps;
  int num_steps = 0;                                         // T
  int num_future_steps = 0;                                  // F = T - obs_steps
  int num_history_steps = 0;                                 // H = obs_steps - kActorFirstStep
  int lane_nodes = kDefaultLaneNodes;                        // P
  int num_actors = 0;                                        // N_a
  int num_lanes = 0;                                         // N_l (lane tokens)
  int num_tokens() const { return num_actors + num_lanes; }  // N

  // ---- actors, in reference order: focal, AV, scored, unscored, fragments ----
  std::vector<std::string> track_ids;          // [N_a] AV2 track ids
  std::vector<ActorBucket> buckets;            // [N_a] trajs_cat
  std::vector<av2::TrackCategory> categories;  // [N_a] AV2 object_category
  std::vector<av2::ObjectType> object_types;   // [N_a]
  std::vector<int64_t> scored_actor_indices;   // actors of category 2/3, focal first
  std::vector<DroppedTrack> dropped_tracks;    // parquet tracks that are not actors, file order
  int num_parquet_tracks = 0;

  // Scene frame: p_S = (p_W - orig_W) * rot_W (row vectors), rot_W = R(theta) row-major.
  std::array<float, 2> orig_W{};  // focal position at the last observed step, m
  std::array<float, 4> rot_W{};   // [[cos, -sin], [sin, cos]] of the focal heading (float32)

  std::vector<float> raw_pos_W;        // [N_a, T, 2] f32 city frame, NN-padded, m
  std::vector<float> raw_ang_W;        // [N_a, T] f32 city heading, NN-padded, rad
  std::vector<float> raw_vel_W;        // [N_a, T, 2] f32 city velocity, 0-padded, m/s
  std::vector<float> pos_A;            // [N_a, T, 2] f32 actor frame, m (trajs_pos)
  std::vector<float> ang_A;            // [N_a, T] f32 actor frame, rad (trajs_ang)
  std::vector<float> vel_A;            // [N_a, T, 2] f32 actor frame, m/s (trajs_vel)
  std::vector<float> ang_cs_A;         // [N_a, T, 2] f32 (cos, sin) of ang_A (TRAJS_ANG_OBS/FUT)
  std::vector<float> actor_ctrs_S;     // [N_a, 2] f32 actor frame origin in the scene frame, m
  std::vector<float> actor_vecs_S;     // [N_a, 2] f32 actor frame (cos, sin) heading, scene frame
  std::vector<int16_t> actor_type;     // [N_a, T, kNumActorTypes] i16 one-hot at observed steps
  std::vector<int16_t> has_flags;      // [N_a, T] i16 1 where a state exists (PAD_OBS / PAD_FUT)
  std::vector<float> actor_features;   // [N_a, kActorChannels, H] f32 ACTORS (steps 2..obs-1)
  std::vector<uint8_t> train_mask;     // [N_a] TRAIN_MASK (all 1)
  std::vector<uint8_t> yaw_loss_mask;  // [N_a] YAW_LOSS_MASK: vehicle/motorcyclist/cyclist/bus

  // ---- lane tokens, in lane-segment (JSON) order, pieces in arc-length order ----
  std::vector<int64_t> map_lane_ids;        // [S] lane segment ids, JSON order
  std::vector<int64_t> lane_token_segment;  // [N_l] index into map_lane_ids of each token
  std::vector<float> node_ctrs_L;           // [N_l, P, 2] f32 node centres, token frame, m
  std::vector<float> node_vecs_L;           // [N_l, P, 2] f32 node vectors, token frame, m
  std::vector<float> lane_ctrs_S;      // [N_l, 2] f32 token anchor (mean of samples), scene frame
  std::vector<float> lane_vecs_S;      // [N_l, 2] f32 token direction (unit), scene frame
  std::vector<int16_t> lane_type;      // [N_l, P, kNumLaneTypes] i16 one-hot
  std::vector<int16_t> intersect;      // [N_l, P] i16
  std::vector<int16_t> cross_left;     // [N_l, P, kNumMarkClasses] i16 one-hot of left_mark_type
  std::vector<int16_t> cross_right;    // [N_l, P, kNumMarkClasses] i16 one-hot of right_mark_type
  std::vector<int16_t> has_left;       // [N_l, P] i16 left neighbour exists ('left')
  std::vector<int16_t> has_right;      // [N_l, P] i16 right neighbour exists ('right')
  std::vector<float> lane_features;    // [N_l, P, kLaneChannels] f32 LANES
  int num_degenerate_lane_tokens = 0;  // tokens that took the DegenerateLanePolicy fallback

  // ---- relative positional encoding over [actors..., lanes...] ----
  std::vector<float> rpe;  // [kRpeChannels, N, N] f32 (RpeChannel order)
};

// Builds the scene from a loaded scenario and its map. Errors name the scenario and the cause:
// invalid options, no focal or no AV track, a map without lane segments (the reference crashes in
// np.concatenate), a centerline without av2::kNumCenterlinePoints points (cul-de-sac; the
// reference asserts), a degenerate lane piece under DegenerateLanePolicy::kError.
Expected<SimplScene> build_simpl_scene(const av2::Scenario& scenario, const av2::StaticMap& map,
                                       const SceneOptions& options = {});

// Recomputes what the reference derives at dataset and collate time (§1.7, §1.8, §1.10) from the
// stored arrays: ang_cs_A, actor_features, train_mask, yaw_loss_mask, lane_features and rpe,
// from pos_A, ang_A, vel_A, actor_type, has_flags, actor/lane ctrs and vecs, the node arrays and
// lane attributes. build_simpl_scene calls it; tests use it after editing the stored arrays.
void derive_model_inputs(SimplScene* scene);

}  // namespace jp::scene
