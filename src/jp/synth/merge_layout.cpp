// An on-ramp merging into the right lane of a divided multi-lane road.
#include <algorithm>
#include <cmath>

#include "jp/synth/layout_common.h"
#include "jp/synth/layouts.h"

namespace jp::synth {

using av2::LaneMarkType;
using av2::LaneType;

RoadLayout build_merge_layout(Rng& rng) {
  RoadLayout layout;
  layout.kind = LayoutKind::kMerge;
  layout.control = JunctionControl::kNone;
  LaneBuilder builder(&layout, &rng);

  const int lanes = rng.bernoulli(0.6) ? 2 : 3;
  const double w = rng.uniform(3.3, 3.8);
  const double median = rng.uniform(0.5, 3.0);
  const double shoulder = rng.uniform(0.6, 2.0);
  const double speed_main = rng.uniform(14.0, 21.0);
  const double speed_ramp = rng.uniform(11.0, 15.0);
  const double up = rng.uniform(120.0, 170.0);
  const double down = rng.uniform(90.0, 140.0);
  const double total = up + down;
  const double half = 0.5 * median + lanes * w + shoulder;
  const LaneMarkType edge = sample_edge_mark(rng);

  const RefLine ref{{-up, 0.0}, 0.0, 0.0};
  const Vec2 merge_point = ref.offset(up, -(0.5 * median + (lanes - 0.5) * w));
  // The ramp: a smooth curve from the right, tangent to the right lane at the merge point.
  const double ramp_width = rng.uniform(3.4, 4.0);
  const double ramp_len = rng.uniform(90.0, 130.0);
  const double lateral_gap = rng.uniform(10.0, 22.0);
  const double start_heading = rng.uniform(0.12, 0.3);
  const Vec2 start = merge_point + Vec2{-ramp_len, -lateral_gap};
  const double chord = distance(start, merge_point);
  const auto dense = cubic_bezier(start, start + 0.3 * chord * unit_from_angle(start_heading),
                                  merge_point - Vec2{0.5 * chord, 0.0}, merge_point, 400);
  const auto ramp_center = resample_uniform(dense, 0.5);
  const double ramp_length = polyline_length(ramp_center);
  // The last ramp segment holds the whole approach to the right lane (the merge zone).
  double approach_s = ramp_length;
  {
    const double ramp_ds = ramp_length / static_cast<double>(ramp_center.size() - 1);
    for (size_t i = 0; i < ramp_center.size(); ++i) {
      if (std::abs(ramp_center[i].y - merge_point.y) < 5.0) {
        approach_s = i * ramp_ds;
        break;
      }
    }
  }
  const double last_len =
      std::min(ramp_length - 20.0, std::max(ramp_length - approach_s + 8.0, rng.uniform(40.0, 55.0)));
  // The main lane's merge segment also holds the whole approach.
  const double merge_seg = std::min(up - 25.0, std::max(rng.uniform(45.0, 60.0),
                                                        last_len + 5.0));
  std::vector<double> stations = split_stations(up - merge_seg, 20.0, 55.0, rng);
  stations.push_back(up);
  {
    const auto tail = split_stations(down, 20.0, 55.0, rng);
    for (size_t i = 1; i < tail.size(); ++i) stations.push_back(up + tail[i]);
  }
  const int merge_segment = static_cast<int>(
      std::find(stations.begin(), stations.end(), up) - stations.begin()) - 1;

  std::vector<LaneSlot> slots;
  for (int i = 0; i < lanes; ++i) {
    LaneSlot slot;
    slot.lateral = -(0.5 * median + (i + 0.5) * w);
    slot.width = w;
    slot.direction = +1;
    slot.high_mark = i == 0 ? LaneMarkType::kSolidYellow : LaneMarkType::kDashedWhite;
    slot.low_mark = i == lanes - 1 ? edge : LaneMarkType::kDashedWhite;
    slot.speed_limit = speed_main;
    slots.push_back(slot);
  }
  for (int i = 0; i < lanes; ++i) {
    LaneSlot slot;
    slot.lateral = 0.5 * median + (i + 0.5) * w;
    slot.width = w;
    slot.direction = -1;
    slot.low_mark = i == 0 ? LaneMarkType::kSolidYellow : LaneMarkType::kDashedWhite;
    slot.high_mark = i == lanes - 1 ? edge : LaneMarkType::kDashedWhite;
    slot.speed_limit = speed_main;
    slots.push_back(slot);
  }
  const RoadLanes road = build_road(builder, ref, stations, slots);
  for (const auto& segment : road.lanes) {
    for (int lane_index : segment) layout.lanes[static_cast<size_t>(lane_index)].rank = 10;
  }
  const int right_slot = lanes - 1;
  const int main_merge = road.lanes[static_cast<size_t>(merge_segment)][right_slot];
  const int main_after = road.lanes[static_cast<size_t>(merge_segment + 1)][right_slot];
  layout.lanes[static_cast<size_t>(main_merge)].right_mark = LaneMarkType::kDashedWhite;

  std::vector<double> cuts = split_stations(ramp_length - last_len, 20.0, 50.0, rng);
  cuts.push_back(ramp_length);
  std::vector<int> ramp_lanes;
  for (size_t seg = 0; seg + 1 < cuts.size(); ++seg) {
    const double ramp_ds = ramp_length / static_cast<double>(ramp_center.size() - 1);
    const size_t i1 = std::min(ramp_center.size() - 1,
                               static_cast<size_t>(std::lround(cuts[seg + 1] / ramp_ds)));
    const size_t i0 = std::min(i1 - 1, static_cast<size_t>(std::lround(cuts[seg] / ramp_ds)));
    const std::vector<Vec2> piece(ramp_center.begin() + static_cast<std::ptrdiff_t>(i0),
                                  ramp_center.begin() + static_cast<std::ptrdiff_t>(i1) + 1);
    LaneSpec spec;
    spec.left_mark = seg + 2 == cuts.size() ? LaneMarkType::kDashedWhite : LaneMarkType::kSolidWhite;
    spec.right_mark = edge;
    spec.speed_limit = speed_ramp;
    const bool last = seg + 2 == cuts.size();
    const int lane = builder.add_lane(piece, ramp_width, last ? w : ramp_width, spec);
    layout.lanes[static_cast<size_t>(lane)].rank = 5;
    if (!ramp_lanes.empty()) builder.connect(ramp_lanes.back(), lane);
    ramp_lanes.push_back(lane);
  }
  builder.connect(ramp_lanes.back(), main_after);
  layout.lanes[static_cast<size_t>(ramp_lanes.back())].left_neighbor = main_merge;
  layout.lanes[static_cast<size_t>(main_merge)].right_neighbor = ramp_lanes.back();

  // Drivable area: the carriageways and the ramp strip.
  layout.drivable_areas_L.push_back(band_polygon(ref, 0.0, total, -half, half));
  layout.drivable_area_ids.push_back(builder.next_drivable_area_id());
  {
    SimLane whole;
    whole.center_L = ramp_center;
    whole.ds = ramp_length / static_cast<double>(ramp_center.size() - 1);
    whole.heading_L.resize(ramp_center.size());
    for (size_t i = 0; i < ramp_center.size(); ++i) {
      const Vec2 a = ramp_center[i == 0 ? 0 : i - 1];
      const Vec2 b = ramp_center[std::min(i + 1, ramp_center.size() - 1)];
      whole.heading_L[i] = std::atan2(b.y - a.y, b.x - a.x);
    }
    layout.drivable_areas_L.push_back(strip_polygon(whole, 0.5 * ramp_width + 0.8));
    layout.drivable_area_ids.push_back(builder.next_drivable_area_id());
  }

  // Sidewalks and roadside objects away from the ramp.
  const double sidewalk = rng.uniform(2.4, 3.0);
  add_sidewalk_walks(layout, ref, 0.0, total, half + sidewalk);
  add_furniture_spots(layout, rng, ref, 2.0, total - 2.0, half + rng.uniform(0.45, 0.6));
  add_sidewalk_walks(layout, ref, up + 15.0, total, -(half + sidewalk));
  add_furniture_spots(layout, rng, ref, up + 15.0, total - 2.0, -(half + rng.uniform(0.45, 0.6)));
  if (shoulder > 1.2 && rng.bernoulli(0.5)) {
    // Cones on the far shoulder (construction).
    const double t0 = rng.uniform(10.0, total - 40.0);
    for (double t = t0; t < t0 + rng.uniform(8.0, 30.0); t += rng.uniform(2.0, 4.0)) {
      PlacementSpot spot;
      spot.center_L = ref.offset(t, half - 0.5 * shoulder);
      spot.max_length = 0.5;
      spot.max_width = 0.5;
      spot.on_road = true;
      layout.spots.push_back(spot);
    }
  }

  layout.focus_L = merge_point;
  layout.city = sample_city_transform(rng);
  finalize_layout(layout);
  return layout;
}

}  // namespace jp::synth
