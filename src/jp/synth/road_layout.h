// A synthetic road layout: the lane graph the traffic simulation drives on (dense centre lines,
// conflict zones, crosswalks, routing tables) and everything needed to write it as an AV2 map
// (sparse 3-D boundaries, mark types, drivable areas, pedestrian crossings).
// Geometry is built in a layout frame `_L` (junction centre or merge point at the origin) and
// placed in the city frame `_W` by `CityTransform`.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

#include "jp/av2/types.h"
#include "jp/synth/geometry.h"

namespace jp::synth {

enum class LayoutKind : uint8_t { kIntersection, kTJunction, kMerge, kStraight };
inline constexpr int kNumLayoutKinds = 4;
std::string_view to_string(LayoutKind kind);
std::optional<LayoutKind> parse_layout_kind(std::string_view text);

// How right of way is assigned at a junction.
enum class JunctionControl : uint8_t { kNone, kAllWayStop, kTwoWayStop, kSignal };
enum class Movement : uint8_t { kNone, kStraight, kRight, kLeft };

// Road users as the simulation classifies them (which lanes they may use, how they move).
enum class AgentClass : uint8_t { kCar, kBus, kBike, kPedestrian, kStatic };
inline constexpr int kNumRoutedClasses = 3;  // car, bus, bike follow lanes
bool class_may_use(AgentClass agent_class, av2::LaneType lane_type);

// Placement of the layout in the city: rotation, translation and a gently sloping ground.
struct CityTransform {
  double rotation = 0.0;  // rad, layout -> city
  Vec2 translation;       // m, city position of the layout origin
  double z0 = 20.0;       // ground height at the layout origin, m
  double grade_x = 0.0;   // dz/dx in the layout frame
  double grade_y = 0.0;   // dz/dy in the layout frame

  Vec2 point_to_city(Vec2 p_L) const { return rotate(p_L, rotation) + translation; }
  Vec2 vector_to_city(Vec2 v_L) const { return rotate(v_L, rotation); }
  double heading_to_city(double heading_L) const { return wrap_angle(heading_L + rotation); }
  double z_at(Vec2 p_L) const { return z0 + grade_x * p_L.x + grade_y * p_L.y; }
};

struct SimLane {
  int64_t id = 0;
  av2::LaneType lane_type = av2::LaneType::kVehicle;
  bool is_intersection = false;
  double ds = 0.5;                  // spacing of the dense samples, m
  double length = 0.0;              // m
  std::vector<Vec2> center_L;       // dense centre line, uniform spacing ds
  std::vector<double> heading_L;    // tangent heading at each sample, rad
  std::vector<double> half_width;   // half lane width at each sample, m
  std::vector<Vec2> left_boundary_L;   // sparse output boundary along travel (left side)
  std::vector<Vec2> right_boundary_L;  // sparse output boundary along travel (right side)
  av2::LaneMarkType left_mark = av2::LaneMarkType::kUnknown;
  av2::LaneMarkType right_mark = av2::LaneMarkType::kUnknown;
  std::vector<int> successors;      // lane indices
  std::vector<int> predecessors;
  int left_neighbor = -1;           // map neighbour on the left (either direction), lane index
  int right_neighbor = -1;
  int left_same = -1;               // same-direction adjacent lane on the left (lane changes)
  int right_same = -1;
  bool allow_lane_change = true;    // lane changes out of this lane allowed
  double speed_limit = 13.4;        // legal limit, m/s
  double max_curvature = 0.0;       // largest centre-line curvature (smoothed over ~2 m), 1/m
  Movement movement = Movement::kNone;  // for junction connectors
  int from_arm = -1;                // junction arm the lane belongs to / enters from
  int to_arm = -1;                  // junction arm a connector exits to
  int rank = 0;                     // right-of-way rank at conflicts (higher goes first)
  double stop_s = -1.0;             // front-bumper stop position on this lane, m (-1: none)
  bool stop_sign = false;           // vehicles must come to a full stop at stop_s
  int signal_group = -1;            // signal group controlling stop_s (-1: none)
  std::vector<int> zones;           // conflict zones involving this lane
  std::vector<int> crossings;       // crosswalk crossings of this lane

  // Centre-line pose at arc length s (extrapolated linearly beyond the ends), shifted by
  // `lateral` metres to the left.
  void pose_at(double s, double lateral, Vec2* point, double* heading) const;
  double heading_at(double s) const;
};

// Where two lanes come close enough for their users' footprints to touch.
enum class ZoneKind : uint8_t { kCrossing, kMerge, kDiverge };
struct ConflictZone {
  ZoneKind kind = ZoneKind::kCrossing;
  std::array<int, 2> lane = {-1, -1};      // the two lanes
  std::array<double, 2> begin = {0, 0};    // core span on each lane (centre-line arc length), m
  std::array<double, 2> end = {0, 0};
};

struct Crosswalk {
  int64_t id = 0;
  std::array<Vec2, 2> edge1_L;   // the two long sides, same direction
  std::array<Vec2, 2> edge2_L;
  Vec2 axis_start_L;             // curb-to-curb walking axis, u = 0 here
  Vec2 axis_dir;                 // unit vector of the axis
  double axis_length = 0.0;      // m
  double width = 0.0;            // m (distance between the edges)
  int signal_group = -1;         // group whose red phase lets pedestrians start (-1: none)
};

// One lane crossing one crosswalk.
struct LaneCrossing {
  int lane = -1;
  int crosswalk = -1;
  double s_begin = 0.0;   // lane arc length where the crosswalk starts / ends, m
  double s_end = 0.0;
  double u_center = 0.0;  // position of the lane centre along the crosswalk axis, m
  double u_half = 0.0;    // half of the lane width along the axis, m
};

// A pedestrian route template: a polyline, crossing one crosswalk or staying on a sidewalk.
struct PedPath {
  std::vector<Vec2> points_L;
  int crosswalk = -1;     // crosswalk crossed between points[cross_index] and points[cross_index+1]
  int cross_index = -1;
};

// A place for a parked or static object.
struct PlacementSpot {
  Vec2 center_L;
  double heading = 0.0;
  double max_length = 0.0;  // m
  double max_width = 0.0;
  bool on_road = false;     // parking strip (drivable) vs. sidewalk furniture zone
};

// A vehicle standing in a lane (breakdown, delivery): other traffic must pass it.
struct LaneBlocker {
  int lane = -1;
  double s = 0.0;
};

// Fixed-time two-group signal: [g0 green][yellow][all red][g1 green][yellow][all red].
struct SignalPlan {
  enum class Light : uint8_t { kGreen, kYellow, kRed };
  bool active = false;
  std::array<double, 2> green_s = {15.0, 15.0};
  double yellow_s = 3.0;
  double all_red_s = 2.0;
  double offset_s = 0.0;

  double cycle_s() const { return green_s[0] + green_s[1] + 2.0 * (yellow_s + all_red_s); }
  Light light(int group, double time_s) const;
  // Seconds until `group` turns green (0 while green).
  double time_until_green(int group, double time_s) const;
  // Seconds of green left for `group` (0 when not green).
  double green_left(int group, double time_s) const;
};

struct ExitGroup {
  std::vector<int> lanes;  // terminal lanes (no successors) of one exit
};

struct RoadLayout {
  LayoutKind kind = LayoutKind::kStraight;
  JunctionControl control = JunctionControl::kNone;
  std::vector<SimLane> lanes;
  std::vector<ConflictZone> zones;
  std::vector<Crosswalk> crosswalks;
  std::vector<LaneCrossing> crossings;
  std::vector<std::vector<Vec2>> drivable_areas_L;  // polygons, first vertex not repeated
  std::vector<int64_t> drivable_area_ids;
  std::vector<PedPath> ped_paths;
  std::vector<PlacementSpot> spots;
  std::vector<LaneBlocker> blockers;
  SignalPlan signal;
  std::vector<int> entry_lanes;     // lanes without predecessors (traffic enters there)
  std::vector<ExitGroup> exit_groups;
  // Remaining cost to reach an exit group: metres plus kLaneChangeCost per lane change,
  // infinity when unreachable; [class][group][lane].
  std::vector<float> route_cost;
  Vec2 focus_L;                     // where the interaction happens (junction centre, merge)
  double max_speed_limit = 0.0;     // m/s, over all lanes
  CityTransform city;

  static constexpr float kLaneChangeCost = 1000.0f;
  float cost(AgentClass agent_class, int group, int lane) const {
    const size_t n = lanes.size();
    return route_cost[(static_cast<size_t>(agent_class) * exit_groups.size() +
                       static_cast<size_t>(group)) * n + static_cast<size_t>(lane)];
  }
};

}  // namespace jp::synth
