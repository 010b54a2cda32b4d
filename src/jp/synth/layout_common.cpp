#include "jp/synth/layout_common.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace jp::synth {

using av2::LaneMarkType;

CityTransform sample_city_transform(Rng& rng) {
  CityTransform city;
  city.rotation = rng.uniform(-std::numbers::pi, std::numbers::pi);
  city.translation = {rng.uniform(-4000.0, 7000.0), rng.uniform(-3000.0, 6000.0)};
  city.z0 = rng.uniform(10.0, 30.0);
  const double grade = rng.uniform(0.002, 0.02);
  const double direction = rng.uniform(-std::numbers::pi, std::numbers::pi);
  city.grade_x = grade * std::cos(direction);
  city.grade_y = grade * std::sin(direction);
  return city;
}

LaneMarkType sample_edge_mark(Rng& rng) {
  return rng.bernoulli(0.7) ? LaneMarkType::kSolidWhite : LaneMarkType::kNone;
}

LaneMarkType sample_divider_mark(Rng& rng, bool single_lane_each_way) {
  const double u = rng.uniform();
  if (single_lane_each_way) {
    if (u < 0.35) return LaneMarkType::kDoubleSolidYellow;
    if (u < 0.6) return LaneMarkType::kSolidYellow;
    if (u < 0.8) return LaneMarkType::kDashedYellow;
    return LaneMarkType::kDashSolidYellow;
  }
  return u < 0.8 ? LaneMarkType::kDoubleSolidYellow : LaneMarkType::kSolidYellow;
}

std::vector<Vec2> strip_polygon(const SimLane& lane, double half_width) {
  std::vector<Vec2> right;
  std::vector<Vec2> left;
  const size_t n = lane.center_L.size();
  const size_t step = std::max<size_t>(1, static_cast<size_t>(std::lround(2.0 / lane.ds)));
  for (size_t i = 0;; i += step) {
    if (i >= n) i = n - 1;
    const Vec2 normal = rot90(unit_from_angle(lane.heading_L[i]));
    right.push_back(lane.center_L[i] - half_width * normal);
    left.push_back(lane.center_L[i] + half_width * normal);
    if (i == n - 1) break;
  }
  std::vector<Vec2> ring = right;
  for (size_t i = left.size(); i-- > 0;) ring.push_back(left[i]);
  return ring;
}

std::vector<Vec2> band_polygon(const RefLine& ref, double t0, double t1, double lat_lo,
                               double lat_hi) {
  const bool curved = std::abs(ref.curvature) > 1e-9;
  const int pieces = curved ? std::max(1, static_cast<int>(std::ceil((t1 - t0) / 4.0))) : 1;
  std::vector<Vec2> ring;
  for (int k = 0; k <= pieces; ++k) ring.push_back(ref.offset(t0 + (t1 - t0) * k / pieces, lat_lo));
  for (int k = pieces; k >= 0; --k) ring.push_back(ref.offset(t0 + (t1 - t0) * k / pieces, lat_hi));
  return ring;
}

int add_crosswalk(LaneBuilder& builder, const RefLine& ref, double t, double width, double lat_lo,
                  double lat_hi, int signal_group) {
  Crosswalk cw;
  cw.id = builder.next_crosswalk_id();
  cw.edge1_L = {ref.offset(t, lat_hi), ref.offset(t, lat_lo)};
  cw.edge2_L = {ref.offset(t + width, lat_hi), ref.offset(t + width, lat_lo)};
  cw.axis_start_L = ref.offset(t + 0.5 * width, lat_hi);
  const Vec2 axis_end = ref.offset(t + 0.5 * width, lat_lo);
  cw.axis_length = distance(cw.axis_start_L, axis_end);
  cw.axis_dir = (1.0 / cw.axis_length) * (axis_end - cw.axis_start_L);
  cw.width = width;
  cw.signal_group = signal_group;
  builder.layout().crosswalks.push_back(cw);
  return static_cast<int>(builder.layout().crosswalks.size()) - 1;
}

void add_crossing_paths(RoadLayout& layout, const RefLine& ref, int crosswalk, double t_mid,
                        double lat_lo, double lat_hi, double sidewalk_offset, double approach_len,
                        double approach_sign) {
  // Waiting points just off the carriageway.
  const double curb_hi = lat_hi + 0.4;
  const double curb_lo = lat_lo - 0.4;
  const double walk_hi = lat_hi + sidewalk_offset;
  const double walk_lo = lat_lo - sidewalk_offset;
  const double t_far = t_mid + approach_sign * approach_len;
  PedPath forward;
  forward.points_L = {ref.offset(t_far, walk_hi), ref.offset(t_mid, walk_hi),
                      ref.offset(t_mid, curb_hi), ref.offset(t_mid, curb_lo),
                      ref.offset(t_mid, walk_lo), ref.offset(t_far, walk_lo)};
  forward.crosswalk = crosswalk;
  forward.cross_index = 2;
  PedPath backward = forward;
  std::reverse(backward.points_L.begin(), backward.points_L.end());
  layout.ped_paths.push_back(std::move(forward));
  layout.ped_paths.push_back(std::move(backward));
}

void add_sidewalk_walks(RoadLayout& layout, const RefLine& ref, double t0, double t1,
                        double lateral) {
  if (t1 - t0 < 10.0) return;
  PedPath forward;
  const bool curved = std::abs(ref.curvature) > 1e-9;
  const int pieces = curved ? std::max(1, static_cast<int>(std::ceil((t1 - t0) / 5.0))) : 1;
  for (int k = 0; k <= pieces; ++k) {
    forward.points_L.push_back(ref.offset(t0 + (t1 - t0) * k / pieces, lateral));
  }
  PedPath backward = forward;
  std::reverse(backward.points_L.begin(), backward.points_L.end());
  layout.ped_paths.push_back(std::move(forward));
  layout.ped_paths.push_back(std::move(backward));
}

void add_parking_spots(RoadLayout& layout, Rng& rng, const RefLine& ref, double t0, double t1,
                       double lateral, double heading_offset) {
  const double pitch = rng.uniform(6.2, 7.2);
  for (double t = t0 + 0.5 * pitch; t + 0.5 * pitch <= t1; t += pitch) {
    PlacementSpot spot;
    spot.center_L = ref.offset(t, lateral);
    spot.heading = wrap_angle(ref.heading_at(t) + heading_offset);
    spot.max_length = pitch - 1.0;
    spot.max_width = 2.1;
    spot.on_road = true;
    layout.spots.push_back(spot);
  }
}

void add_furniture_spots(RoadLayout& layout, Rng& rng, const RefLine& ref, double t0, double t1,
                         double lateral) {
  double t = t0 + rng.uniform(0.0, 6.0);
  while (t + 1.0 < t1) {
    PlacementSpot spot;
    spot.center_L = ref.offset(t, lateral);
    spot.heading = wrap_angle(ref.heading_at(t) + (rng.bernoulli(0.5) ? 0.0 : std::numbers::pi));
    spot.max_length = 2.0;
    spot.max_width = 0.7;
    spot.on_road = false;
    layout.spots.push_back(spot);
    t += rng.uniform(3.0, 12.0);
  }
}

}  // namespace jp::synth
