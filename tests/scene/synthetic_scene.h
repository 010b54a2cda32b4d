// Test helper: small hand-made AV2 scenarios and maps (no shared files needed).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "jp/av2/scenario.h"
#include "jp/av2/static_map.h"

namespace jp::testing {

// A straight lane from (x0, y) to (x1, y), 3.5 m wide, boundaries with `points` vertices.
inline av2::LaneSegment straight_lane(int64_t id, double x0, double x1, double y, int points = 2) {
  av2::LaneSegment lane;
  lane.id = id;
  lane.lane_type = av2::LaneType::kVehicle;
  lane.left_mark_type = av2::LaneMarkType::kDashedWhite;
  lane.right_mark_type = av2::LaneMarkType::kSolidWhite;
  for (int k = 0; k < points; ++k) {
    const double x = x0 + (x1 - x0) * k / (points - 1);
    lane.left_boundary_W.push_back({x, y + 1.75, 0.0});
    lane.right_boundary_W.push_back({x, y - 1.75, 0.0});
  }
  return lane;
}

inline av2::StaticMap make_map(std::vector<av2::LaneSegment> lanes) {
  auto map = av2::StaticMap::from_elements({}, std::move(lanes), {}, "synthetic map");
  if (!map) throw std::runtime_error(map.error());
  return std::move(map).value();
}

// A track with states at `timesteps`, moving along +x at 10 m/s from (x0, y0) at t = 0.
inline av2::Track make_track(std::string id, av2::TrackCategory category,
                             const std::vector<int>& timesteps, double x0, double y0,
                             av2::ObjectType type = av2::ObjectType::kVehicle) {
  av2::Track track;
  track.track_id = std::move(id);
  track.category = category;
  track.object_type = type;
  for (const int t : timesteps) {
    av2::ObjectState state;
    state.timestep = t;
    state.observed = t < 50;
    state.x_W = x0 + 1.0 * t;
    state.y_W = y0 + 0.01 * t;
    state.heading_W = 0.01 + 0.001 * t;
    state.vx_W = 10.0;
    state.vy_W = 0.1;
    track.states.push_back(state);
  }
  return track;
}

inline std::vector<int> steps(int begin, int end) {
  std::vector<int> out;
  for (int t = begin; t < end; ++t) out.push_back(t);
  return out;
}

// Focal "1" and "AV" on the lane, both fully observed over 0..109.
inline av2::Scenario base_scenario() {
  av2::Scenario scenario;
  scenario.scenario_id = "synthetic-0000";
  scenario.city = "nowhere";
  scenario.focal_track_id = "1";
  scenario.tracks.push_back(make_track("1", av2::TrackCategory::kFocalTrack, steps(0, 110), 0, 0));
  scenario.tracks.push_back(
      make_track("AV", av2::TrackCategory::kUnscoredTrack, steps(0, 110), -10, 3.5));
  return scenario;
}

// Sorts tracks by id, as the av2 loader orders them.
inline void sort_tracks(av2::Scenario& scenario) {
  std::sort(scenario.tracks.begin(), scenario.tracks.end(),
            [](const av2::Track& a, const av2::Track& b) { return a.track_id < b.track_id; });
}

}  // namespace jp::testing
