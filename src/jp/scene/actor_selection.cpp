#include "jp/scene/actor_selection.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace jp::scene {

MapPointIndex::MapPointIndex(std::vector<double> points_xy_W, int points_per_segment,
                             double radius_m)
    : points_xy_W_(std::move(points_xy_W)),
      points_per_segment_(points_per_segment),
      radius_m_(radius_m),
      radius_sq_slack_(radius_m * radius_m * (1.0 + 1e-9)) {
  JP_CHECK(points_per_segment_ > 0, "points_per_segment must be positive");
  const size_t num_segments = points_xy_W_.size() / (2 * static_cast<size_t>(points_per_segment_));
  boxes_.resize(num_segments * 4);
  // The boxes only prune: they are grown by the radius plus a slack, so a pruned segment has
  // |dx| or |dy| clearly above the radius and cannot hold a point within it.
  const double grow = radius_m_ * (1.0 + 1e-9) + 1e-9;
  for (size_t seg = 0; seg < num_segments; ++seg) {
    double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
    double max_x = -min_x, max_y = -min_x;
    for (int k = 0; k < points_per_segment_; ++k) {
      const double* p = &points_xy_W_[(seg * points_per_segment_ + k) * 2];
      min_x = std::min(min_x, p[0]);
      max_x = std::max(max_x, p[0]);
      min_y = std::min(min_y, p[1]);
      max_y = std::max(max_y, p[1]);
    }
    boxes_[seg * 4 + 0] = min_x - grow;
    boxes_[seg * 4 + 1] = min_y - grow;
    boxes_[seg * 4 + 2] = max_x + grow;
    boxes_[seg * 4 + 3] = max_y + grow;
  }
}

bool MapPointIndex::any_within(const double* points_xy_W, int num_points) const {
  const size_t num_segments = boxes_.size() / 4;
  for (int i = 0; i < num_points; ++i) {
    const double x = points_xy_W[2 * i];
    const double y = points_xy_W[2 * i + 1];
    for (size_t seg = 0; seg < num_segments; ++seg) {
      const double* box = &boxes_[seg * 4];
      if (x < box[0] || y < box[1] || x > box[2] || y > box[3]) continue;
      const double* q = &points_xy_W_[seg * points_per_segment_ * 2];
      for (int k = 0; k < points_per_segment_; ++k) {
        // numpy: sqrt(dx*dx + dy*dy) per pair (np.linalg.norm over the last axis).
        const double dx = x - q[2 * k];
        const double dy = y - q[2 * k + 1];
        const double d2 = dx * dx + dy * dy;
        // Squared distances decide all but the boundary case, which gets the exact sqrt test.
        if (d2 <= radius_sq_slack_ && std::sqrt(d2) <= radius_m_) return true;
      }
    }
  }
  return false;
}

Expected<ActorSelection> select_actors(const av2::Scenario& scenario,
                                       const MapPointIndex& map_points, const SceneOptions& options,
                                       int num_steps) {
  const std::vector<av2::Track>& tracks = scenario.tracks;
  // Bucketing walks the tracks in file order (av2 loader order = sorted by track id).
  int focal_index = -1;
  int av_index = -1;
  std::vector<int> scored, unscored, fragments;
  std::vector<std::pair<int, DroppedTrack>> dropped;  // (file index, track)
  for (int index = 0; index < static_cast<int>(tracks.size()); ++index) {
    const av2::Track& track = tracks[index];
    if (track.track_id == scenario.focal_track_id &&
        track.category == av2::TrackCategory::kFocalTrack) {
      focal_index = index;
    } else if (track.track_id == "AV") {
      av_index = index;  // the reference keeps the last one; track ids are unique anyway
    } else if (track.category == av2::TrackCategory::kScoredTrack) {
      scored.push_back(index);
    } else if (track.category == av2::TrackCategory::kUnscoredTrack) {
      unscored.push_back(index);
    } else if (track.category == av2::TrackCategory::kTrackFragment) {
      fragments.push_back(index);
    } else {
      // A FOCAL_TRACK category on a track that is not the focal id falls through every branch
      // of the reference's if/elif chain: it is silently never a candidate.
      dropped.push_back({index, {track.track_id, DropReason::kNoBucket}});
    }
  }
  if (focal_index < 0) {
    return Error{"scenario " + scenario.scenario_id + ": no focal track (id '" +
                 scenario.focal_track_id + "' with category FOCAL_TRACK)"};
  }
  if (av_index < 0) return Error{"scenario " + scenario.scenario_id + ": no 'AV' track"};

  std::vector<std::pair<int, ActorBucket>> candidates;
  candidates.reserve(tracks.size());
  candidates.push_back({focal_index, ActorBucket::kFocal});
  candidates.push_back({av_index, ActorBucket::kAv});
  for (const int index : scored) candidates.push_back({index, ActorBucket::kScored});
  for (const int index : unscored) candidates.push_back({index, ActorBucket::kUnscored});
  for (const int index : fragments) candidates.push_back({index, ActorBucket::kFragment});

  const int last_obs = options.obs_steps - 1;
  std::vector<double> first_states_xy;
  first_states_xy.reserve(2 * static_cast<size_t>(options.obs_steps));
  ActorSelection selection;
  selection.tracks.reserve(candidates.size());
  selection.buckets.reserve(candidates.size());
  for (const auto& [index, bucket] : candidates) {
    const av2::Track& track = tracks[index];
    // States the scene uses: timesteps < T (a test-mode scene ignores later states).
    const auto end = std::lower_bound(
        track.states.begin(), track.states.end(), num_steps,
        [](const av2::ObjectState& state, int step) { return state.timestep < step; });
    const auto begin = track.states.begin();
    if (begin == end || begin->timestep > last_obs) {
      dropped.push_back({index, {track.track_id, DropReason::kFutureOnly}});
      continue;
    }
    if (track.state_at(last_obs) == nullptr) {
      dropped.push_back({index, {track.track_id, DropReason::kNotObservedAtNow}});
      continue;
    }
    if (bucket == ActorBucket::kUnscored || bucket == ActorBucket::kFragment) {
      // Quirk 8B.2 (mirrored by default): `traj_pos[:obs_len]` = the first obs_len *recorded*
      // states, which for a late-starting track include future states.
      first_states_xy.clear();
      int count = 0;
      for (auto it = begin; it != end && count < options.obs_steps; ++it) {
        if (options.far_filter_observed_steps_only && it->timestep > last_obs) break;
        first_states_xy.push_back(it->x_W);
        first_states_xy.push_back(it->y_W);
        ++count;
      }
      if (!map_points.any_within(first_states_xy.data(), count)) {
        dropped.push_back({index, {track.track_id, DropReason::kFarFromMap}});
        continue;
      }
    }
    selection.tracks.push_back(&track);
    selection.buckets.push_back(bucket);
  }
  std::sort(dropped.begin(), dropped.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  selection.dropped.reserve(dropped.size());
  for (auto& entry : dropped) selection.dropped.push_back(std::move(entry.second));
  return selection;
}

}  // namespace jp::scene
