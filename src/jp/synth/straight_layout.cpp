// A multi-lane straight or gently curved road.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "jp/synth/layout_common.h"
#include "jp/synth/layouts.h"

namespace jp::synth {

using av2::LaneMarkType;
using av2::LaneType;

RoadLayout build_straight_layout(Rng& rng) {
  RoadLayout layout;
  layout.kind = LayoutKind::kStraight;
  layout.control = JunctionControl::kNone;
  LaneBuilder builder(&layout, &rng);

  const double u_lanes = rng.uniform();
  const int lanes = u_lanes < 0.5 ? 2 : (u_lanes < 0.85 ? 3 : 4);
  const double w = rng.uniform(3.0, 3.8);
  const double median = rng.bernoulli(0.3) ? rng.uniform(0.8, 3.0) : 0.0;
  const bool bus[2] = {rng.bernoulli(0.3), rng.bernoulli(0.3)};
  const double bus_width = rng.uniform(3.3, 3.8);
  const double bike = rng.bernoulli(0.35) ? rng.uniform(1.5, 2.0) : 0.0;
  const double parking = rng.bernoulli(0.45) ? rng.uniform(2.2, 2.6) : 0.0;
  const double speed = rng.uniform(11.0, 20.0);
  // Long enough that traffic at the limit stays on the road for the 11 s of a scenario, so that
  // fully observed focal and AV tracks exist.
  const double length = rng.uniform(1.0, 1.25) * (11.0 * speed) + rng.uniform(110.0, 160.0);
  double curvature = 0.0;
  if (rng.bernoulli(0.5)) {
    curvature = (rng.bernoulli(0.5) ? 1.0 : -1.0) / rng.uniform(350.0, 1500.0);
  }
  const LaneMarkType edge = sample_edge_mark(rng);
  const LaneMarkType divider =
      median > 0.0 ? LaneMarkType::kSolidYellow : sample_divider_mark(rng, false);

  // Cross-section per side (side 0 travels with the reference line on its right half).
  std::vector<LaneSlot> slots;
  double side_width = 0.0;
  std::array<int, 2> right_car_slot = {-1, -1};
  for (int side = 0; side < 2; ++side) {
    const double sign = side == 0 ? -1.0 : 1.0;
    const int direction = side == 0 ? +1 : -1;
    double offset = 0.5 * median;
    struct Piece {
      double width;
      LaneType type;
    };
    std::vector<Piece> pieces;
    for (int i = 0; i < lanes; ++i) pieces.push_back({w, LaneType::kVehicle});
    if (bus[side]) pieces.push_back({bus_width, LaneType::kBus});
    if (bike > 0.0) pieces.push_back({bike, LaneType::kBike});
    for (size_t i = 0; i < pieces.size(); ++i) {
      LaneSlot slot;
      slot.width = pieces[i].width;
      slot.lateral = sign * (offset + 0.5 * slot.width);
      slot.direction = direction;
      slot.lane_type = pieces[i].type;
      slot.speed_limit = speed;
      LaneMarkType inner = LaneMarkType::kDashedWhite;
      if (i == 0) {
        inner = divider;
      } else if (pieces[i].type != pieces[i - 1].type) {
        inner = pieces[i].type == LaneType::kBus && rng.bernoulli(0.4)
                    ? LaneMarkType::kDashSolidWhite
                    : LaneMarkType::kSolidWhite;
      }
      LaneMarkType outer = LaneMarkType::kDashedWhite;
      if (i + 1 == pieces.size()) {
        outer = edge;
      } else if (pieces[i + 1].type != pieces[i].type) {
        outer = LaneMarkType::kSolidWhite;
      }
      // Inner line is at the smaller |lateral|.
      if (side == 0) {
        slot.high_mark = inner;
        slot.low_mark = outer;
      } else {
        slot.low_mark = inner;
        slot.high_mark = outer;
      }
      if (pieces[i].type == LaneType::kVehicle) right_car_slot[side] = static_cast<int>(slots.size());
      slots.push_back(slot);
      offset += slot.width;
    }
    side_width = std::max(side_width, offset + parking);
  }
  // Both sides carry the same pieces except the bus lanes: use the wider side for the area.
  const double half = side_width;

  const RefLine ref{{-0.5 * length, 0.0}, 0.0, curvature};
  const auto stations = split_stations(length, 20.0, 60.0, rng);
  const RoadLanes road = build_road(builder, ref, stations, slots);

  layout.drivable_areas_L.push_back(band_polygon(ref, 0.0, length, -half, half));
  layout.drivable_area_ids.push_back(builder.next_drivable_area_id());

  // Optional mid-block crosswalk.
  double cw_t = -1.0;
  double cw_width = 0.0;
  const double sidewalk = rng.uniform(2.4, 3.0);  // crossing pedestrians' approach line
  if (rng.bernoulli(0.55)) {
    cw_width = rng.uniform(3.0, 5.0);
    cw_t = 0.5 * length + rng.uniform(-25.0, 25.0);
    const int cw = add_crosswalk(builder, ref, cw_t, cw_width, -half, half, -1);
    const double t_mid = cw_t + 0.5 * cw_width;
    add_crossing_paths(layout, ref, cw, t_mid, -half, half, sidewalk, rng.uniform(12.0, 35.0), +1.0);
    add_crossing_paths(layout, ref, cw, t_mid, -half, half, sidewalk, rng.uniform(12.0, 35.0), -1.0);
  }
  auto away_from_crosswalk = [&](double t0, double t1, double margin) {
    std::vector<std::pair<double, double>> ranges;
    if (cw_t < 0.0) {
      ranges.push_back({t0, t1});
    } else {
      if (cw_t - margin > t0) ranges.push_back({t0, cw_t - margin});
      if (cw_t + cw_width + margin < t1) ranges.push_back({cw_t + cw_width + margin, t1});
    }
    return ranges;
  };
  const double walk_offset = sidewalk + 2.2;  // beyond the crossing approaches
  for (double sign : {-1.0, 1.0}) {
    add_sidewalk_walks(layout, ref, 0.0, length, sign * (half + walk_offset));
    for (const auto& [t0, t1] : away_from_crosswalk(2.0, length - 2.0, 4.0)) {
      add_furniture_spots(layout, rng, ref, t0, t1, sign * (half + rng.uniform(0.45, 0.6)));
    }
    if (parking > 0.0) {
      for (const auto& [t0, t1] : away_from_crosswalk(4.0, length - 4.0, 12.0)) {
        add_parking_spots(layout, rng, ref, t0, t1, sign * (half - 0.5 * parking),
                          sign < 0 ? 0.0 : std::numbers::pi);
      }
    }
  }

  // A vehicle standing in the right car lane of one direction (breakdown, delivery).
  Vec2 focus = ref.point(0.5 * length);
  if (cw_t >= 0.0) focus = ref.point(cw_t + 0.5 * cw_width);
  if (lanes >= 2 && rng.bernoulli(0.6)) {
    const int side = rng.uniform_int(0, 1);
    const int slot = right_car_slot[side];
    double t = rng.uniform(0.45, 0.7) * length;
    if (side == 1) t = length - t;
    if (cw_t < 0.0 || std::abs(t - cw_t) > 35.0) {
      for (size_t seg = 0; seg + 1 < stations.size(); ++seg) {
        if (t >= stations[seg] && t < stations[seg + 1]) {
          const int lane = road.lanes[seg][static_cast<size_t>(slot)];
          const SimLane& sim_lane = layout.lanes[static_cast<size_t>(lane)];
          const double frac = (t - stations[seg]) / (stations[seg + 1] - stations[seg]);
          const double s = (side == 0 ? frac : 1.0 - frac) * sim_lane.length;
          if (s > 5.0 && s < sim_lane.length - 5.0) {
            layout.blockers.push_back({lane, s});
            if (cw_t < 0.0) focus = ref.point(t);
          }
          break;
        }
      }
    }
  }

  layout.focus_L = focus;
  layout.city = sample_city_transform(rng);
  finalize_layout(layout);
  return layout;
}

}  // namespace jp::synth
