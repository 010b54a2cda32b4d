// Adds lanes, crosswalks and areas to a RoadLayout under construction, with AV2-style ids.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "jp/av2/types.h"
#include "jp/synth/geometry.h"
#include "jp/synth/rng.h"
#include "jp/synth/road_layout.h"

namespace jp::synth {

struct LaneSpec {
  av2::LaneType lane_type = av2::LaneType::kVehicle;  // who may use the lane
  bool is_intersection = false;                         // lies inside a junction box
  av2::LaneMarkType left_mark = av2::LaneMarkType::kNone;   // paint of the left boundary
  av2::LaneMarkType right_mark = av2::LaneMarkType::kNone;  // paint of the right boundary
  double speed_limit = 13.4;                            // m/s
};

class LaneBuilder {
 public:
  LaneBuilder(RoadLayout* layout, Rng* rng);

  // Adds a lane following `center_L` (>= 2 points, any spacing; resampled to ~0.5 m) with a
  // width varying linearly from width_begin to width_end. When the sparse output boundaries are
  // not given they are offset from the centre line and sampled every ~2.5 m.
  int add_lane(std::span<const Vec2> center_L, double width_begin, double width_end,
               const LaneSpec& spec, std::vector<Vec2> left_boundary_L = {},
               std::vector<Vec2> right_boundary_L = {});
  // Adds a successor edge (and the matching predecessor edge).
  void connect(int from_lane, int to_lane);

  int64_t next_drivable_area_id();
  int64_t next_crosswalk_id();
  RoadLayout& layout() { return *layout_; }
  Rng& rng() { return *rng_; }

 private:
  RoadLayout* layout_;
  Rng* rng_;
  int64_t next_lane_id_;
  int64_t next_area_id_;
  int64_t next_crosswalk_id_;
};

// A road reference line: a straight line (curvature 0) or a circular arc, parameterised by
// station t (arc length along the line).
struct RefLine {
  Vec2 origin_L;          // point at station 0
  double heading = 0.0;   // heading at station 0, rad
  double curvature = 0.0; // 1/m, positive turns left

  Vec2 point(double t) const;
  double heading_at(double t) const { return heading + curvature * t; }
  Vec2 offset(double t, double lateral) const;
};

// One lane position in a road cross-section.
struct LaneSlot {
  double lateral = 0.0;  // centre offset from the reference line, left positive, m
  double width = 3.5;    // m
  int direction = +1;    // +1 travels with increasing station, -1 against
  av2::LaneType lane_type = av2::LaneType::kVehicle;
  av2::LaneMarkType low_mark = av2::LaneMarkType::kSolidWhite;   // line at lateral - width/2
  av2::LaneMarkType high_mark = av2::LaneMarkType::kSolidWhite;  // line at lateral + width/2
  double speed_limit = 13.4;  // m/s
};

// Lanes of a road: lanes[segment][slot], segment k spanning stations[k]..stations[k+1].
struct RoadLanes {
  std::vector<std::vector<int>> lanes;
};

// Builds one lane per slot and segment, joins consecutive segments along each slot's
// direction and sets left/right neighbours between touching slots (same-direction neighbours
// also become lane-change partners when both are motor lanes).
RoadLanes build_road(LaneBuilder& builder, const RefLine& ref, std::span<const double> stations,
                     std::span<const LaneSlot> slots);

// Splits [0, length] into segments of roughly min_len..max_len metres (AV2-like 10-60 m);
// returns the stations including both ends. `first_len` > 0 fixes the first segment.
std::vector<double> split_stations(double length, double min_len, double max_len, Rng& rng,
                                   double first_len = -1.0);

}  // namespace jp::synth
