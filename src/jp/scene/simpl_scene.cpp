#include "jp/scene/simpl_scene.h"

#include <algorithm>
#include <cmath>
#include <span>

#include "jp/scene/actor_selection.h"
#include "jp/scene/lane_tokens.h"
#include "jp/scene/reference_numerics.h"
#include "jp/scene/rpe.h"

namespace jp::scene {

namespace {

using numerics::np_cos_f32;
using numerics::np_sin_f32;

int actor_type_index(av2::ObjectType type) {
  switch (type) {
    case av2::ObjectType::kVehicle:
      return kActorTypeVehicle;
    case av2::ObjectType::kPedestrian:
      return kActorTypePedestrian;
    case av2::ObjectType::kMotorcyclist:
      return kActorTypeMotorcyclist;
    case av2::ObjectType::kCyclist:
      return kActorTypeCyclist;
    case av2::ObjectType::kBus:
      return kActorTypeBus;
    case av2::ObjectType::kUnknown:
      return kActorTypeUnknown;
    case av2::ObjectType::kStatic:
    case av2::ObjectType::kBackground:
    case av2::ObjectType::kConstruction:
    case av2::ObjectType::kRiderlessBicycle:
      return kActorTypeOther;
  }
  return kActorTypeOther;
}

inline std::array<float, 4> rotation_f32(float theta) {
  const float c = np_cos_f32(theta);
  const float s = np_sin_f32(theta);
  return {c, -s, s, c};
}

// §1.3: per kept track, the city-frame arrays with nearest-neighbour padding of position and
// heading (forward fill, then the leading gap takes the first observation), zero velocity at
// missing steps, and the type one-hot only where a state exists. Values are cast to float32.
void fill_raw_arrays(const av2::Track& track, int actor, int num_steps, SimplScene* scene) {
  const size_t base = static_cast<size_t>(actor) * num_steps;
  float* pos = &scene->raw_pos_W[base * 2];
  float* ang = &scene->raw_ang_W[base];
  float* vel = &scene->raw_vel_W[base * 2];
  int16_t* has = &scene->has_flags[base];
  int16_t* type = &scene->actor_type[base * kNumActorTypes];
  const int type_index = actor_type_index(track.object_type);
  for (const av2::ObjectState& state : track.states) {
    if (state.timestep < 0 || state.timestep >= num_steps) continue;
    const int t = state.timestep;
    has[t] = 1;
    pos[2 * t] = static_cast<float>(state.x_W);
    pos[2 * t + 1] = static_cast<float>(state.y_W);
    ang[t] = static_cast<float>(state.heading_W);
    vel[2 * t] = static_cast<float>(state.vx_W);
    vel[2 * t + 1] = static_cast<float>(state.vy_W);
    type[t * kNumActorTypes + type_index] = 1;
  }
  int first = -1;
  int last = -1;
  for (int t = 0; t < num_steps; ++t) {
    if (has[t]) {
      if (first < 0) first = t;
      last = t;
    } else if (last >= 0) {
      pos[2 * t] = pos[2 * last];
      pos[2 * t + 1] = pos[2 * last + 1];
      ang[t] = ang[last];
    }
  }
  for (int t = 0; t < first; ++t) {
    pos[2 * t] = pos[2 * first];
    pos[2 * t + 1] = pos[2 * first + 1];
    ang[t] = ang[first];
  }
}

}  // namespace

std::string_view to_string(ActorBucket bucket) {
  switch (bucket) {
    case ActorBucket::kFocal:
      return "focal";
    case ActorBucket::kAv:
      return "av";
    case ActorBucket::kScored:
      return "score";
    case ActorBucket::kUnscored:
      return "unscore";
    case ActorBucket::kFragment:
      return "frag";
  }
  return "?";
}

std::string_view to_string(DropReason reason) {
  switch (reason) {
    case DropReason::kNoBucket:
      return "no_bucket";
    case DropReason::kFutureOnly:
      return "future_only";
    case DropReason::kNotObservedAtNow:
      return "not_observed_at_49";
    case DropReason::kFarFromMap:
      return "far_from_map";
  }
  return "?";
}

void derive_model_inputs(SimplScene* scene_ptr) {
  SimplScene& scene = *scene_ptr;
  const int num_actors = scene.num_actors;
  const int T = scene.num_steps;
  const int now = scene.obs_steps - 1;
  const size_t steps_total = static_cast<size_t>(num_actors) * T;
  // §1.7 TRAJS_ANG_OBS/FUT: (cos, sin) of the actor-frame heading, numpy float32 trig.
  scene.ang_cs_A.resize(steps_total * 2);
  numerics::np_sincos_f32_array(scene.ang_A.data(), steps_total, scene.ang_cs_A.data());

  // §1.10 ACTORS [N_a, 14, H]: channel-major over history steps 2..obs-1 (quirk 8A.1).
  const int H = scene.num_history_steps;
  scene.actor_features.assign(static_cast<size_t>(num_actors) * kActorChannels * H, 0.0f);
  scene.train_mask.assign(num_actors, 1);  // §1.7: every actor is trained on
  scene.yaw_loss_mask.assign(num_actors, 0);
  for (int a = 0; a < num_actors; ++a) {
    const size_t base = static_cast<size_t>(a) * T;
    const float* pos = &scene.pos_A[base * 2];
    const float* cs = &scene.ang_cs_A[base * 2];
    const float* vel = &scene.vel_A[base * 2];
    const int16_t* type = &scene.actor_type[base * kNumActorTypes];
    const int16_t* has = &scene.has_flags[base];
    float* feature = &scene.actor_features[static_cast<size_t>(a) * kActorChannels * H];
    for (int h = 0; h < H; ++h) {
      const int t = h + kActorFirstStep;
      feature[kActorDx * H + h] = pos[2 * t] - pos[2 * (t - 1)];
      feature[kActorDy * H + h] = pos[2 * t + 1] - pos[2 * (t - 1) + 1];
      feature[kActorCos * H + h] = cs[2 * t];
      feature[kActorSin * H + h] = cs[2 * t + 1];
      feature[kActorVx * H + h] = vel[2 * t];
      feature[kActorVy * H + h] = vel[2 * t + 1];
      for (int c = 0; c < kNumActorTypes; ++c) {
        feature[(kActorType + c) * H + h] = type[t * kNumActorTypes + c];
      }
      feature[kActorHas * H + h] = has[t];
    }
    // §1.7 YAW_LOSS_MASK: the type at the last observed step is vehicle-like.
    const int16_t* type_now = &type[now * kNumActorTypes];
    const int type_index =
        static_cast<int>(std::find(type_now, type_now + kNumActorTypes, 1) - type_now);
    scene.yaw_loss_mask[a] =
        (type_index == kActorTypeVehicle || type_index == kActorTypeMotorcyclist ||
         type_index == kActorTypeCyclist || type_index == kActorTypeBus)
            ? 1
            : 0;
  }

  // §1.10 LANES [N_l, P, 16]: node geometry and the per-lane attributes broadcast to every node.
  const size_t num_nodes = static_cast<size_t>(scene.num_lanes) * scene.lane_nodes;
  scene.lane_features.assign(num_nodes * kLaneChannels, 0.0f);
  for (size_t node = 0; node < num_nodes; ++node) {
    float* feature = &scene.lane_features[node * kLaneChannels];
    feature[kLaneCtrX] = scene.node_ctrs_L[2 * node];
    feature[kLaneCtrY] = scene.node_ctrs_L[2 * node + 1];
    feature[kLaneVecX] = scene.node_vecs_L[2 * node];
    feature[kLaneVecY] = scene.node_vecs_L[2 * node + 1];
    feature[kLaneIntersect] = scene.intersect[node];
    for (int c = 0; c < kNumLaneTypes; ++c) {
      feature[kLaneType + c] = scene.lane_type[node * kNumLaneTypes + c];
    }
    for (int c = 0; c < kNumMarkClasses; ++c) {
      feature[kLaneCrossLeft + c] = scene.cross_left[node * kNumMarkClasses + c];
      feature[kLaneCrossRight + c] = scene.cross_right[node * kNumMarkClasses + c];
    }
    feature[kLaneHasLeft] = scene.has_left[node];
    feature[kLaneHasRight] = scene.has_right[node];
  }

  // ---- RPE over [actors..., lanes...] ----
  const size_t n = static_cast<size_t>(scene.num_tokens());
  std::vector<float> ctrs(n * 2);
  std::vector<float> vecs(n * 2);
  std::copy(scene.actor_ctrs_S.begin(), scene.actor_ctrs_S.end(), ctrs.begin());
  std::copy(scene.lane_ctrs_S.begin(), scene.lane_ctrs_S.end(), ctrs.begin() + 2 * num_actors);
  std::copy(scene.actor_vecs_S.begin(), scene.actor_vecs_S.end(), vecs.begin());
  std::copy(scene.lane_vecs_S.begin(), scene.lane_vecs_S.end(), vecs.begin() + 2 * num_actors);
  scene.rpe.resize(kRpeChannels * n * n);
  compute_rpe(ctrs, vecs, scene.rpe.data());
}

Expected<SimplScene> build_simpl_scene(const av2::Scenario& scenario, const av2::StaticMap& map,
                                       const SceneOptions& options) {
  if (Status status = options.validate(); !status) return status;
  const std::string context = "scenario " + scenario.scenario_id;

  SimplScene scene;
  scene.scenario_id = scenario.scenario_id;
  scene.city = scenario.city;
  switch (options.future_mode) {
    case FutureMode::kAuto:
      scene.has_future = scenario.has_future();
      break;
    case FutureMode::kWithFuture:
      scene.has_future = true;
      break;
    case FutureMode::kNoFuture:
      scene.has_future = false;
      break;
  }
  const int obs = options.obs_steps;
  const int T = scene.has_future ? obs + options.pred_steps : obs;
  scene.obs_steps = obs;
  scene.num_steps = T;
  scene.num_future_steps = T - obs;
  scene.num_history_steps = obs - kActorFirstStep;
  scene.lane_nodes = options.lane_nodes;
  scene.num_parquet_tracks = static_cast<int>(scenario.tracks.size());

  // ---- map centerlines (xy), shared by the far-from-map test and the lane tokens ----
  const auto& segments = map.lane_segments();
  if (segments.empty()) return Error{context + ": the map has no lane segments"};
  const int cl_points = av2::kNumCenterlinePoints;
  std::vector<double> centerlines_xy(segments.size() * cl_points * 2);
  for (size_t seg = 0; seg < segments.size(); ++seg) {
    const av2::Centerline centerline = map.centerline(seg);
    if (static_cast<int>(centerline.points_W.size()) != cl_points) {
      return Error{context + ": lane segment " + std::to_string(segments[seg].id) +
                   " has a centerline of " + std::to_string(centerline.points_W.size()) +
                   " points, SIMPL needs " + std::to_string(cl_points) +
                   " (the reference asserts)"};
    }
    for (int k = 0; k < cl_points; ++k) {
      centerlines_xy[(seg * cl_points + k) * 2] = centerline.points_W[k].x;
      centerlines_xy[(seg * cl_points + k) * 2 + 1] = centerline.points_W[k].y;
    }
  }

  // ---- actors ----
  const MapPointIndex map_points(centerlines_xy, cl_points, options.far_from_map_dist_m);
  JP_ASSIGN_OR_RETURN(ActorSelection selection, select_actors(scenario, map_points, options, T));
  const int num_actors = static_cast<int>(selection.tracks.size());
  scene.num_actors = num_actors;
  scene.dropped_tracks = std::move(selection.dropped);
  scene.buckets = std::move(selection.buckets);
  scene.track_ids.reserve(num_actors);
  scene.categories.reserve(num_actors);
  scene.object_types.reserve(num_actors);
  for (int a = 0; a < num_actors; ++a) {
    const av2::Track& track = *selection.tracks[a];
    scene.track_ids.push_back(track.track_id);
    scene.categories.push_back(track.category);
    scene.object_types.push_back(track.object_type);
    if (track.category == av2::TrackCategory::kScoredTrack ||
        track.category == av2::TrackCategory::kFocalTrack) {
      scene.scored_actor_indices.push_back(a);
    }
  }

  const size_t steps_total = static_cast<size_t>(num_actors) * T;
  scene.raw_pos_W.assign(steps_total * 2, 0.0f);
  scene.raw_ang_W.assign(steps_total, 0.0f);
  scene.raw_vel_W.assign(steps_total * 2, 0.0f);
  scene.has_flags.assign(steps_total, 0);
  scene.actor_type.assign(steps_total * kNumActorTypes, 0);
  for (int a = 0; a < num_actors; ++a) fill_raw_arrays(*selection.tracks[a], a, T, &scene);

  // §1.4 scene frame: focal (actor 0) at the last observed step, all float32.
  const int now = obs - 1;
  scene.orig_W = {scene.raw_pos_W[2 * now], scene.raw_pos_W[2 * now + 1]};
  const float theta_scene = scene.raw_ang_W[now];
  scene.rot_W = rotation_f32(theta_scene);

  // §1.4 + §1.5 in one pass per actor: scene frame, then the actor frame at its last observed
  // step. Each product rounds as the reference's float32 `.dot` does (reference_numerics.h: the
  // N-d and the 2-D numpy dot fuse different products).
  scene.pos_A.resize(steps_total * 2);
  scene.ang_A.resize(steps_total);
  scene.vel_A.resize(steps_total * 2);
  scene.actor_ctrs_S.resize(static_cast<size_t>(num_actors) * 2);
  scene.actor_vecs_S.resize(static_cast<size_t>(num_actors) * 2);
  std::vector<float> pos_S(static_cast<size_t>(T) * 2);
  std::vector<float> ang_S(T);
  std::vector<float> vel_S(static_cast<size_t>(T) * 2);
  using numerics::DotRounding;
  for (int a = 0; a < num_actors; ++a) {
    const size_t base = static_cast<size_t>(a) * T;
    const float* raw_ang = &scene.raw_ang_W[base];
    // Scene frame: `(trajs_pos - orig).dot(rot)` on the [N, T, 2] array (numpy N-d dot).
    numerics::rotate_rows_f32(&scene.raw_pos_W[base * 2], T, scene.orig_W[0], scene.orig_W[1],
                              scene.rot_W.data(), DotRounding::kNumpyNd, pos_S.data());
    numerics::rotate_rows_f32(&scene.raw_vel_W[base * 2], T, 0.0f, 0.0f, scene.rot_W.data(),
                              DotRounding::kNumpyNd, vel_S.data());
    for (int t = 0; t < T; ++t) ang_S[t] = raw_ang[t] - theta_scene;
    const float ctr_x = pos_S[2 * now];
    const float ctr_y = pos_S[2 * now + 1];
    const float theta = ang_S[now];
    const std::array<float, 4> rot = rotation_f32(theta);
    scene.actor_ctrs_S[2 * a] = ctr_x;
    scene.actor_ctrs_S[2 * a + 1] = ctr_y;
    scene.actor_vecs_S[2 * a] = rot[0];      // np.cos(theta)
    scene.actor_vecs_S[2 * a + 1] = rot[2];  // np.sin(theta)
    // Actor frame: `(traj_pos - orig_act).dot(rot_act)` per actor, [T, 2] (OpenBLAS gemm).
    numerics::rotate_rows_f32(pos_S.data(), T, ctr_x, ctr_y, rot.data(), DotRounding::kBlasGemm,
                              &scene.pos_A[base * 2]);
    numerics::rotate_rows_f32(vel_S.data(), T, 0.0f, 0.0f, rot.data(), DotRounding::kBlasGemm,
                              &scene.vel_A[base * 2]);
    float* ang = &scene.ang_A[base];
    for (int t = 0; t < T; ++t) ang[t] = ang_S[t] - theta;
  }

  // ---- lane tokens ----
  if (Status status =
          build_lane_tokens(map, centerlines_xy, scene.orig_W, scene.rot_W, options, &scene);
      !status) {
    return status;
  }

  derive_model_inputs(&scene);
  return scene;
}

}  // namespace jp::scene
