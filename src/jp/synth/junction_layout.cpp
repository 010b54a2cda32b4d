// 4-way intersections and T-junctions.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "jp/synth/layout_common.h"
#include "jp/synth/layouts.h"

namespace jp::synth {

namespace {

using av2::LaneMarkType;
using av2::LaneType;
constexpr double kPi = std::numbers::pi;

// Cross-section of one road through the junction (the same on both of its arms).
struct RoadSpec {
  int lanes = 1;                 // vehicle lanes per direction
  double lane_width = 3.5;       // m
  double median = 0.0;           // painted median between the directions, m (hosts the pocket)
  bool pocket = false;           // left-turn pocket next to the median in the last segment
  double bike_width = 0.0;       // bike lane each side, m (0: none)
  double parking_width = 0.0;    // parking strip each side, m (0: none)
  double speed_limit = 13.4;     // m/s
  bool major = true;             // has priority under two-way stop control
  LaneMarkType divider_mark = LaneMarkType::kDoubleSolidYellow;
  LaneMarkType edge_mark = LaneMarkType::kSolidWhite;

  double half_width() const {
    return 0.5 * median + lanes * lane_width + bike_width + parking_width;
  }
};

RoadSpec sample_road(Rng& rng, bool major) {
  RoadSpec road;
  road.major = major;
  if (major) {
    const double u = rng.uniform();
    road.lanes = u < 0.3 ? 1 : (u < 0.8 ? 2 : 3);
  } else {
    road.lanes = rng.bernoulli(0.7) ? 1 : 2;
  }
  road.lane_width = rng.uniform(3.0, 3.8);
  road.pocket = rng.bernoulli(major ? 0.65 : 0.3);
  road.median = road.pocket ? road.lane_width * rng.uniform(0.9, 1.0) : 0.0;
  road.bike_width = rng.bernoulli(0.3) ? rng.uniform(1.5, 2.0) : 0.0;
  road.parking_width = rng.bernoulli(0.4) ? rng.uniform(2.2, 2.6) : 0.0;
  road.speed_limit = major ? rng.uniform(11.0, 17.0) : rng.uniform(8.5, 13.5);
  road.divider_mark = sample_divider_mark(rng, road.lanes == 1);
  road.edge_mark = sample_edge_mark(rng);
  return road;
}

struct Arm {
  double angle = 0.0;       // outward direction, rad
  Vec2 u;                   // outward unit vector
  Vec2 n;                   // left normal of u (the inbound side)
  int road = 0;             // index into the road specs
  double length = 100.0;    // from the box edge to the map edge, m
  double box = 10.0;        // distance of the box edge (lane ends) from the centre, m
  double minus_start = 0.0; // station (from the centre) where the -n edge leaves the corner
  double plus_end = 0.0;    // station where the +n edge meets the next corner
  bool crosswalk = false;
  double cw_width = 4.0;
  RefLine ref;              // station 0 at the box edge
  std::vector<double> stations;
  RoadLanes lanes;          // [segment][slot]
  std::vector<int> out_slot;
  std::vector<int> in_slot;
  int out_bike_slot = -1;
  int in_bike_slot = -1;
  int pocket = -1;          // lane index of the left-turn pocket, or -1

  int in_lane(int seg, int i) const { return lanes.lanes[seg][in_slot[i]]; }
  int out_lane(int seg, int i) const { return lanes.lanes[seg][out_slot[i]]; }
};

bool intersect_lines(Vec2 a0, Vec2 da, Vec2 b0, Vec2 db, Vec2* out) {
  const double den = cross(da, db);
  if (std::abs(den) < 1e-9) return false;
  const double s = cross(b0 - a0, db) / den;
  *out = a0 + s * da;
  return true;
}

struct Corner {
  bool rounded = false;
  double radius = 0.0;       // curb radius, m
  Vec2 t1;                   // tangent point on arm k's +n edge
  Vec2 t2;                   // tangent point on arm k+1's -n edge
  std::vector<Vec2> arc;     // interior arc points (t1, t2 excluded)
};

std::vector<LaneSlot> arm_slots(const RoadSpec& road, Arm& arm) {
  std::vector<LaneSlot> slots;
  const double m = road.median;
  const double w = road.lane_width;
  const bool bike = road.bike_width > 0.0;
  const LaneMarkType inner = m > 0.0 ? LaneMarkType::kSolidYellow : road.divider_mark;
  for (int i = 0; i < road.lanes; ++i) {
    LaneSlot slot;
    slot.lateral = -(0.5 * m + (i + 0.5) * w);
    slot.width = w;
    slot.direction = +1;
    slot.high_mark = i == 0 ? inner : LaneMarkType::kDashedWhite;
    slot.low_mark = i == road.lanes - 1 ? (bike ? LaneMarkType::kSolidWhite : road.edge_mark)
                                        : LaneMarkType::kDashedWhite;
    slot.speed_limit = road.speed_limit;
    arm.out_slot.push_back(static_cast<int>(slots.size()));
    slots.push_back(slot);
  }
  if (bike) {
    LaneSlot slot;
    slot.lateral = -(0.5 * m + road.lanes * w + 0.5 * road.bike_width);
    slot.width = road.bike_width;
    slot.direction = +1;
    slot.lane_type = LaneType::kBike;
    slot.high_mark = LaneMarkType::kSolidWhite;
    slot.low_mark = road.edge_mark;
    slot.speed_limit = road.speed_limit;
    arm.out_bike_slot = static_cast<int>(slots.size());
    slots.push_back(slot);
  }
  for (int i = 0; i < road.lanes; ++i) {
    LaneSlot slot;
    slot.lateral = 0.5 * m + (i + 0.5) * w;
    slot.width = w;
    slot.direction = -1;
    slot.low_mark = i == 0 ? inner : LaneMarkType::kDashedWhite;
    slot.high_mark = i == road.lanes - 1 ? (bike ? LaneMarkType::kSolidWhite : road.edge_mark)
                                         : LaneMarkType::kDashedWhite;
    slot.speed_limit = road.speed_limit;
    arm.in_slot.push_back(static_cast<int>(slots.size()));
    slots.push_back(slot);
  }
  if (bike) {
    LaneSlot slot;
    slot.lateral = 0.5 * m + road.lanes * w + 0.5 * road.bike_width;
    slot.width = road.bike_width;
    slot.direction = -1;
    slot.lane_type = LaneType::kBike;
    slot.low_mark = LaneMarkType::kSolidWhite;
    slot.high_mark = road.edge_mark;
    slot.speed_limit = road.speed_limit;
    arm.in_bike_slot = static_cast<int>(slots.size());
    slots.push_back(slot);
  }
  return slots;
}

// Smoothstep used for the pocket taper.
double smooth(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

void add_pocket(LaneBuilder& builder, const RoadSpec& road, Arm& arm) {
  auto& lanes = builder.layout().lanes;
  const double seg0 = arm.stations[1];
  const double taper = std::min(seg0 - 6.0, builder.rng().uniform(10.0, 16.0));
  const double l0 = 0.5 * road.median + 0.5 * road.lane_width;
  std::vector<Vec2> center;
  const int steps = static_cast<int>(std::ceil(seg0 / 0.5));
  for (int k = 0; k <= steps; ++k) {
    const double t = seg0 * (1.0 - static_cast<double>(k) / steps);
    const double lateral = l0 * (1.0 - smooth((seg0 - t) / taper));
    center.push_back(arm.ref.offset(t, lateral));
  }
  LaneSpec spec;
  spec.left_mark = LaneMarkType::kSolidYellow;
  spec.right_mark = LaneMarkType::kSolidWhite;
  spec.speed_limit = road.speed_limit;
  const int pocket = builder.add_lane(center, road.lane_width, road.median, spec);
  const int lane0 = arm.in_lane(0, 0);
  const int out0 = arm.out_lane(0, 0);
  builder.connect(arm.in_lane(1, 0), pocket);
  SimLane& p = lanes[static_cast<size_t>(pocket)];
  p.left_neighbor = out0;
  p.right_neighbor = lane0;
  p.allow_lane_change = false;
  lanes[static_cast<size_t>(lane0)].left_neighbor = pocket;
  lanes[static_cast<size_t>(lane0)].left_mark = LaneMarkType::kSolidWhite;
  lanes[static_cast<size_t>(out0)].left_neighbor = pocket;
  arm.pocket = pocket;
}

Movement movement_between(const Arm& from, const Arm& to) {
  const double delta = angle_diff(to.angle, from.angle + kPi);
  if (std::abs(delta) < 0.6) return Movement::kStraight;
  return delta > 0 ? Movement::kLeft : Movement::kRight;
}

int turn_rank(Movement movement) {
  switch (movement) {
    case Movement::kStraight: return 3;
    case Movement::kRight: return 2;
    case Movement::kLeft: return 1;
    default: return 0;
  }
}

// A right turn hugging the curb: straight, an arc concentric with the curb fillet (radius
// grown by the lane's distance from the curb), straight. Empty when it does not fit.
std::vector<Vec2> corner_turn(Vec2 start, const Arm& from, Vec2 end, const Arm& to,
                              double from_half_width, double to_half_width, double curb_radius) {
  const double d_from = from_half_width - dot(start, from.n);   // lane centre to curb
  const double d_to = to_half_width + dot(end, to.n);
  Vec2 p;
  if (!intersect_lines(start, from.u, end, to.u, &p)) return {};
  double gap = to.angle - from.angle;
  if (gap <= 0) gap += 2.0 * kPi;
  const double radius = curb_radius + std::min(d_from, d_to);
  const double tangent = radius / std::tan(0.5 * gap);
  const Vec2 t1 = p + tangent * from.u;
  const Vec2 t2 = p + tangent * to.u;
  if (dot(t1, from.u) > dot(start, from.u) || dot(t2, to.u) > dot(end, to.u)) return {};
  const Vec2 bisector = (1.0 / norm(from.u + to.u)) * (from.u + to.u);
  const Vec2 center = p + (radius / std::sin(0.5 * gap)) * bisector;
  std::vector<Vec2> path;
  auto add_line = [&](Vec2 a, Vec2 b) {
    const int n = std::max(1, static_cast<int>(std::ceil(distance(a, b) / 0.25)));
    for (int i = 0; i < n; ++i) path.push_back(lerp(a, b, static_cast<double>(i) / n));
  };
  add_line(start, t1);
  const double a1 = std::atan2(t1.y - center.y, t1.x - center.x);
  const double a2 = std::atan2(t2.y - center.y, t2.x - center.x);
  const double sweep = angle_diff(a2, a1);
  const int n_arc = std::max(4, static_cast<int>(std::ceil(std::abs(sweep) * radius / 0.25)));
  for (int i = 0; i < n_arc; ++i) path.push_back(center + radius * unit_from_angle(a1 + sweep * i / n_arc));
  add_line(t2, end);
  path.push_back(end);
  return resample_uniform(path, 0.5);
}

}  // namespace

RoadLayout build_junction_layout(int num_arms, Rng& rng) {
  RoadLayout layout;
  layout.kind = num_arms == 4 ? LayoutKind::kIntersection : LayoutKind::kTJunction;
  LaneBuilder builder(&layout, &rng);

  const RoadSpec roads[2] = {sample_road(rng, true), sample_road(rng, false)};
  {
    const double u = rng.uniform();
    if (num_arms == 4) {
      layout.control = u < 0.3 ? JunctionControl::kAllWayStop
                               : (u < 0.7 ? JunctionControl::kTwoWayStop : JunctionControl::kSignal);
    } else {
      layout.control = u < 0.2 ? JunctionControl::kAllWayStop
                               : (u < 0.8 ? JunctionControl::kTwoWayStop : JunctionControl::kSignal);
    }
  }
  if (layout.control == JunctionControl::kSignal) {
    layout.signal.active = true;
    layout.signal.green_s = {rng.uniform(10.0, 22.0), rng.uniform(8.0, 18.0)};
    layout.signal.yellow_s = 3.0;
    layout.signal.all_red_s = rng.uniform(1.5, 2.5);
    layout.signal.offset_s = rng.uniform(0.0, layout.signal.cycle_s());
  }

  // Arms, sorted counter-clockwise by angle.
  std::vector<Arm> arms;
  const double skew = rng.uniform(-0.2, 0.2);
  if (num_arms == 4) {
    const double angles[4] = {0.0, 0.5 * kPi + skew, kPi, 1.5 * kPi + skew};
    for (int k = 0; k < 4; ++k) {
      Arm arm;
      arm.angle = angles[k];
      arm.road = k % 2;
      arms.push_back(arm);
    }
  } else {
    const bool stem_left = rng.bernoulli(0.5);
    const double stem = (stem_left ? 0.5 * kPi : 1.5 * kPi) + 1.3 * skew;
    std::vector<std::pair<double, int>> list = {{0.0, 0}, {kPi, 0}, {stem, 1}};
    std::sort(list.begin(), list.end());
    for (const auto& [angle, road] : list) {
      Arm arm;
      arm.angle = angle;
      arm.road = road;
      arms.push_back(arm);
    }
  }
  const int n_arms = static_cast<int>(arms.size());
  for (Arm& arm : arms) {
    arm.u = unit_from_angle(arm.angle);
    arm.n = rot90(arm.u);
    arm.length = rng.uniform(70.0, 140.0);
    arm.crosswalk = rng.bernoulli(0.85);
    arm.cw_width = rng.uniform(3.0, 4.5);
    arm.box = 4.0;
  }

  // Corners between consecutive arms: curb fillets; they set how far the lanes start.
  std::vector<Corner> corners(static_cast<size_t>(n_arms));
  for (int k = 0; k < n_arms; ++k) {
    Arm& a = arms[static_cast<size_t>(k)];
    Arm& b = arms[static_cast<size_t>((k + 1) % n_arms)];
    double gap = b.angle - a.angle;
    if (gap <= 0) gap += 2.0 * kPi;
    Corner& corner = corners[static_cast<size_t>(k)];
    if (gap > 2.6) continue;  // a straight side (the T-junction's through road)
    const double wa = roads[a.road].half_width();
    const double wb = roads[b.road].half_width();
    Vec2 p;
    if (!intersect_lines(wa * a.n, a.u, -wb * b.n, b.u, &p)) continue;
    const double radius = rng.uniform(4.0, 9.0);
    const double tangent = radius / std::tan(0.5 * gap);
    corner.rounded = true;
    corner.radius = radius;
    corner.t1 = p + tangent * a.u;
    corner.t2 = p + tangent * b.u;
    const Vec2 bisector = (1.0 / norm(a.u + b.u)) * (a.u + b.u);
    const Vec2 center = p + (radius / std::sin(0.5 * gap)) * bisector;
    const double a1 = std::atan2(corner.t1.y - center.y, corner.t1.x - center.x);
    const double a2 = std::atan2(corner.t2.y - center.y, corner.t2.x - center.x);
    const double sweep = angle_diff(a2, a1);
    constexpr int kArcPoints = 6;
    for (int j = 1; j < kArcPoints; ++j) {
      const double angle = a1 + sweep * j / kArcPoints;
      corner.arc.push_back(center + radius * unit_from_angle(angle));
    }
    a.box = std::max(a.box, dot(corner.t1, a.u) + 0.5);
    b.box = std::max(b.box, dot(corner.t2, b.u) + 0.5);
  }
  for (int k = 0; k < n_arms; ++k) {
    Arm& arm = arms[static_cast<size_t>(k)];
    const Corner& prev = corners[static_cast<size_t>((k + n_arms - 1) % n_arms)];
    const Corner& next = corners[static_cast<size_t>(k)];
    arm.box += rng.uniform(0.5, 2.5);
    arm.minus_start = prev.rounded ? dot(prev.t2, arm.u) : arm.box;
    arm.plus_end = next.rounded ? dot(next.t1, arm.u) : arm.box;
    arm.ref = RefLine{arm.box * arm.u, arm.angle, 0.0};
  }

  // Arm lanes.
  for (int k = 0; k < n_arms; ++k) {
    Arm& arm = arms[static_cast<size_t>(k)];
    const RoadSpec& road = roads[arm.road];
    const double cw_extra = arm.crosswalk ? 0.5 + arm.cw_width : 0.0;
    const double seg0 = rng.uniform(16.0, 30.0) + (road.pocket ? 8.0 : 0.0) + cw_extra;
    arm.length = std::max(arm.length, seg0 + 30.0);
    arm.stations = split_stations(arm.length, 20.0, 55.0, rng, seg0);
    const auto slots = arm_slots(road, arm);
    arm.lanes = build_road(builder, arm.ref, arm.stations, slots);
    auto& lanes = layout.lanes;
    const bool solid_near_box = rng.bernoulli(0.5);
    for (size_t seg = 0; seg < arm.lanes.lanes.size(); ++seg) {
      for (int lane_index : arm.lanes.lanes[seg]) {
        SimLane& lane = lanes[static_cast<size_t>(lane_index)];
        lane.from_arm = k;
        if (seg == 0) {
          lane.allow_lane_change = false;
          if (solid_near_box) {
            if (lane.left_mark == LaneMarkType::kDashedWhite) lane.left_mark = LaneMarkType::kSolidWhite;
            if (lane.right_mark == LaneMarkType::kDashedWhite) lane.right_mark = LaneMarkType::kSolidWhite;
          }
        }
      }
    }
    if (road.pocket) {
      add_pocket(builder, road, arm);
      lanes[static_cast<size_t>(arm.pocket)].from_arm = k;
    }
    // Stop lines on the inbound lanes of the last segment (before the crosswalk).
    std::vector<int> inbound;
    for (int i = 0; i < road.lanes; ++i) inbound.push_back(arm.in_lane(0, i));
    if (arm.in_bike_slot >= 0) inbound.push_back(arm.lanes.lanes[0][arm.in_bike_slot]);
    if (arm.pocket >= 0) inbound.push_back(arm.pocket);
    for (int lane_index : inbound) {
      SimLane& lane = lanes[static_cast<size_t>(lane_index)];
      lane.stop_s = lane.length - (arm.crosswalk ? cw_extra + 1.0 : 1.0);
      lane.stop_sign = layout.control == JunctionControl::kAllWayStop ||
                       (layout.control == JunctionControl::kTwoWayStop && !road.major);
      lane.signal_group = layout.control == JunctionControl::kSignal ? arm.road : -1;
    }
  }

  // Connectors through the box.
  for (int k = 0; k < n_arms; ++k) {
    const Arm& from = arms[static_cast<size_t>(k)];
    const RoadSpec& from_road = roads[from.road];
    for (int q = 0; q < n_arms; ++q) {
      if (q == k) continue;
      const Arm& to = arms[static_cast<size_t>(q)];
      const RoadSpec& to_road = roads[to.road];
      const Movement movement = movement_between(from, to);
      std::vector<std::pair<int, int>> pairs;
      std::vector<std::pair<int, int>> bike_pairs;
      if (movement == Movement::kStraight) {
        for (int i = 0; i < std::min(from_road.lanes, to_road.lanes); ++i) {
          pairs.push_back({from.in_lane(0, i), to.out_lane(0, i)});
        }
      } else if (movement == Movement::kRight) {
        pairs.push_back({from.in_lane(0, from_road.lanes - 1), to.out_lane(0, to_road.lanes - 1)});
      } else {
        pairs.push_back({from.pocket >= 0 ? from.pocket : from.in_lane(0, 0), to.out_lane(0, 0)});
      }
      if (from.in_bike_slot >= 0 && to.out_bike_slot >= 0 && movement != Movement::kLeft) {
        bike_pairs.push_back(
            {from.lanes.lanes[0][from.in_bike_slot], to.lanes.lanes[0][to.out_bike_slot]});
      }
      int rank = turn_rank(movement);
      if (layout.control == JunctionControl::kTwoWayStop) rank += from_road.major ? 10 : 0;
      if (layout.control == JunctionControl::kAllWayStop) rank = 10;
      const Corner& corner = corners[static_cast<size_t>(k)];
      const bool around_corner = movement == Movement::kRight && q == (k + 1) % n_arms && corner.rounded;
      auto add_connector = [&](int in_lane, int out_lane, LaneType type) {
        const SimLane& a = layout.lanes[static_cast<size_t>(in_lane)];
        const SimLane& b = layout.lanes[static_cast<size_t>(out_lane)];
        std::vector<Vec2> center;
        if (around_corner) {
          center = corner_turn(a.center_L.back(), from, b.center_L.front(), to,
                               roads[from.road].half_width(), roads[to.road].half_width(),
                               corner.radius);
        }
        if (center.empty()) {
          center = connector_curve(a.center_L.back(), a.heading_L.back(), b.center_L.front(),
                                   b.heading_L.front(), 0.5);
        }
        LaneSpec spec;
        spec.lane_type = type;
        spec.is_intersection = true;
        spec.left_mark = LaneMarkType::kNone;
        spec.right_mark = LaneMarkType::kNone;
        spec.speed_limit = std::min(a.speed_limit, b.speed_limit);
        const double w0 = 2.0 * a.half_width.back();
        const double w1 = 2.0 * b.half_width.front();
        const int c = builder.add_lane(center, w0, w1, spec);
        SimLane& lane = layout.lanes[static_cast<size_t>(c)];
        lane.movement = movement;
        lane.from_arm = k;
        lane.to_arm = q;
        lane.rank = rank;
        lane.allow_lane_change = false;
        builder.connect(in_lane, c);
        builder.connect(c, out_lane);
      };
      for (const auto& [a, b] : pairs) add_connector(a, b, LaneType::kVehicle);
      for (const auto& [a, b] : bike_pairs) add_connector(a, b, LaneType::kBike);
    }
  }

  // Drivable area: the arms plus the box with filleted corners (one counter-clockwise ring).
  {
    std::vector<Vec2> ring;
    for (int k = 0; k < n_arms; ++k) {
      const Arm& arm = arms[static_cast<size_t>(k)];
      const double w = roads[arm.road].half_width();
      const double far = arm.box + arm.length;
      ring.push_back(arm.minus_start * arm.u - w * arm.n);
      ring.push_back(far * arm.u - w * arm.n);
      ring.push_back(far * arm.u + w * arm.n);
      ring.push_back(arm.plus_end * arm.u + w * arm.n);
      for (const Vec2& p : corners[static_cast<size_t>(k)].arc) ring.push_back(p);
    }
    layout.drivable_areas_L.push_back(std::move(ring));
    layout.drivable_area_ids.push_back(builder.next_drivable_area_id());
  }

  // Crosswalks, pedestrians, parking and street furniture.
  for (int k = 0; k < n_arms; ++k) {
    Arm& arm = arms[static_cast<size_t>(k)];
    const RoadSpec& road = roads[arm.road];
    const double w = road.half_width();
    const double sidewalk = rng.uniform(2.4, 3.0);
    double furniture_from = 3.0;
    if (arm.crosswalk) {
      const int group = layout.control == JunctionControl::kSignal ? arm.road : -1;
      const int cw = add_crosswalk(builder, arm.ref, 0.5, arm.cw_width, -w, w, group);
      const double t_mid = 0.5 + 0.5 * arm.cw_width;
      add_crossing_paths(layout, arm.ref, cw, t_mid, -w, w, sidewalk, rng.uniform(12.0, 30.0), +1.0);
      furniture_from = arm.cw_width + 4.0;
    }
    const double walk_from = furniture_from + 1.0;
    add_sidewalk_walks(layout, arm.ref, walk_from, arm.length, w + sidewalk + 2.2);
    add_sidewalk_walks(layout, arm.ref, walk_from, arm.length, -(w + sidewalk + 2.2));
    add_furniture_spots(layout, rng, arm.ref, furniture_from, arm.length - 2.0,
                        w + rng.uniform(0.45, 0.6));
    add_furniture_spots(layout, rng, arm.ref, furniture_from, arm.length - 2.0,
                        -(w + rng.uniform(0.45, 0.6)));
    if (road.parking_width > 0.0) {
      const double lateral = w - 0.5 * road.parking_width;
      add_parking_spots(layout, rng, arm.ref, arm.stations[1] + 3.0, arm.length - 3.0, lateral, kPi);
      add_parking_spots(layout, rng, arm.ref, arm.stations[1] + 3.0, arm.length - 3.0, -lateral, 0.0);
    }
  }

  layout.focus_L = {0.0, 0.0};
  layout.city = sample_city_transform(rng);
  finalize_layout(layout);
  return layout;
}

RoadLayout build_layout(LayoutKind kind, Rng& rng) {
  switch (kind) {
    case LayoutKind::kIntersection: return build_junction_layout(4, rng);
    case LayoutKind::kTJunction: return build_junction_layout(3, rng);
    case LayoutKind::kMerge: return build_merge_layout(rng);
    case LayoutKind::kStraight: return build_straight_layout(rng);
  }
  return build_straight_layout(rng);
}

}  // namespace jp::synth
