// What `jointpred inspect` reports about one scenario and its map.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "jp/av2/scenario.h"
#include "jp/av2/static_map.h"

namespace jp::av2 {

struct ScenarioSummary {
  std::string scenario_id;
  std::string city;
  std::string focal_track_id;
  int64_t num_tracks = 0;
  int64_t num_rows = 0;
  std::array<int64_t, kNumObjectTypes> rows_by_object_type{};
  std::array<int64_t, kNumObjectTypes> tracks_by_object_type{};
  std::array<int64_t, kNumTrackCategories> rows_by_category{};
  std::array<int64_t, kNumTrackCategories> tracks_by_category{};
  std::vector<std::string> scored_track_ids;  // categories 2 and 3, focal first
  int64_t num_observed_rows = 0;              // `observed` = true
  int64_t num_future_rows = 0;
  int64_t tracks_at_current_step = 0;         // tracks with a state at timestep 49
  int max_timestep = 0;
  bool has_future = false;
  int64_t num_lane_segments = 0;
  int64_t num_intersection_lanes = 0;
  int64_t num_pedestrian_crossings = 0;
  int64_t num_drivable_areas = 0;
};

ScenarioSummary summarize(const Scenario& scenario, const StaticMap& map);

}  // namespace jp::av2
