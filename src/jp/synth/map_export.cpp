#include "jp/synth/map_export.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace jp::synth {

namespace {

double round_cm(double value) { return std::round(value * 100.0) / 100.0; }

av2::Point3 to_point3(const CityTransform& city, Vec2 p_L) {
  const Vec2 p_W = city.point_to_city(p_L);
  return {round_cm(p_W.x), round_cm(p_W.y), round_cm(city.z_at(p_L))};
}

std::vector<av2::Point3> to_points3(const CityTransform& city, const std::vector<Vec2>& points) {
  std::vector<av2::Point3> out;
  out.reserve(points.size());
  for (const Vec2& p : points) out.push_back(to_point3(city, p));
  return out;
}

}  // namespace

av2::StaticMap to_static_map(const RoadLayout& layout) {
  av2::StaticMap map;
  const CityTransform& city = layout.city;
  std::vector<size_t> order(layout.lanes.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return layout.lanes[a].id < layout.lanes[b].id; });
  auto id_of = [&](int index) { return layout.lanes[static_cast<size_t>(index)].id; };
  map.lane_segments_.reserve(order.size());
  for (size_t index : order) {
    const SimLane& lane = layout.lanes[index];
    av2::LaneSegment segment;
    segment.id = lane.id;
    segment.is_intersection = lane.is_intersection;
    segment.lane_type = lane.lane_type;
    segment.left_boundary_W = to_points3(city, lane.left_boundary_L);
    segment.right_boundary_W = to_points3(city, lane.right_boundary_L);
    segment.left_mark_type = lane.left_mark;
    segment.right_mark_type = lane.right_mark;
    for (int p : lane.predecessors) segment.predecessors.push_back(id_of(p));
    for (int s : lane.successors) segment.successors.push_back(id_of(s));
    if (lane.left_neighbor >= 0) segment.left_neighbor_id = id_of(lane.left_neighbor);
    if (lane.right_neighbor >= 0) segment.right_neighbor_id = id_of(lane.right_neighbor);
    // 2-D centre line, spacing <= 2 m, ends at the midpoints of the boundary ends.
    const int count = std::max(2, static_cast<int>(std::ceil(lane.length / 2.0 - 1e-9)) + 1);
    const auto resampled = resample_count(lane.center_L, count);
    segment.json_centerline_W.reserve(resampled.size());
    for (const Vec2& p : resampled) {
      const Vec2 p_W = city.point_to_city(p);
      segment.json_centerline_W.push_back({round_cm(p_W.x), round_cm(p_W.y), 0.0});
    }
    auto midpoint = [](const av2::Point3& a, const av2::Point3& b) {
      return av2::Point3{round_cm(0.5 * (a.x + b.x)), round_cm(0.5 * (a.y + b.y)), 0.0};
    };
    segment.json_centerline_W.front() =
        midpoint(segment.left_boundary_W.front(), segment.right_boundary_W.front());
    segment.json_centerline_W.back() =
        midpoint(segment.left_boundary_W.back(), segment.right_boundary_W.back());
    map.lane_index_by_id_[segment.id] = map.lane_segments_.size();
    map.lane_segments_.push_back(std::move(segment));
  }
  for (size_t a = 0; a < layout.drivable_areas_L.size(); ++a) {
    av2::DrivableArea area;
    area.id = layout.drivable_area_ids[a];
    area.boundary_W = to_points3(city, layout.drivable_areas_L[a]);
    map.drivable_areas_.push_back(std::move(area));
  }
  for (const Crosswalk& cw : layout.crosswalks) {
    av2::PedestrianCrossing crossing;
    crossing.id = cw.id;
    crossing.edge1_W = {to_point3(city, cw.edge1_L[0]), to_point3(city, cw.edge1_L[1])};
    crossing.edge2_W = {to_point3(city, cw.edge2_L[0]), to_point3(city, cw.edge2_L[1])};
    map.crossings_.push_back(crossing);
  }
  return map;
}

}  // namespace jp::synth
