#include "jp/av2/scenario_summary.h"

#include <algorithm>

namespace jp::av2 {

ScenarioSummary summarize(const Scenario& scenario, const StaticMap& map) {
  ScenarioSummary summary;
  summary.scenario_id = scenario.scenario_id;
  summary.city = scenario.city;
  summary.focal_track_id = scenario.focal_track_id;
  summary.num_tracks = static_cast<int64_t>(scenario.tracks.size());
  summary.num_rows = scenario.num_rows;
  for (const Track& track : scenario.tracks) {
    const auto rows = static_cast<int64_t>(track.states.size());
    const int type = static_cast<int>(track.object_type);
    const int category = static_cast<int>(track.category);
    summary.rows_by_object_type[type] += rows;
    summary.tracks_by_object_type[type] += 1;
    summary.rows_by_category[category] += rows;
    summary.tracks_by_category[category] += 1;
    for (const ObjectState& state : track.states) {
      (state.observed ? summary.num_observed_rows : summary.num_future_rows) += 1;
      summary.max_timestep = std::max(summary.max_timestep, state.timestep);
    }
    if (track.has_state_at(kCurrentStep)) ++summary.tracks_at_current_step;
  }
  for (const Track* track : scenario.scored_tracks()) {
    summary.scored_track_ids.push_back(track->track_id);
  }
  summary.has_future = scenario.has_future();
  summary.num_lane_segments = static_cast<int64_t>(map.lane_segments().size());
  summary.num_intersection_lanes = std::count_if(
      map.lane_segments().begin(), map.lane_segments().end(),
      [](const LaneSegment& lane) { return lane.is_intersection; });
  summary.num_pedestrian_crossings = static_cast<int64_t>(map.pedestrian_crossings().size());
  summary.num_drivable_areas = static_cast<int64_t>(map.drivable_areas().size());
  return summary;
}

}  // namespace jp::av2
