#include "jp/synth/lane_builder.h"

#include <algorithm>
#include <cmath>

#include "jp/core/check.h"

namespace jp::synth {

namespace {

constexpr double kDenseSpacing = 0.5;  // m, simulation centre-line resolution

// Numerical tangent headings of a dense polyline (central differences).
std::vector<double> tangent_headings(const std::vector<Vec2>& points) {
  const size_t n = points.size();
  std::vector<double> headings(n);
  for (size_t i = 0; i < n; ++i) {
    const Vec2 a = points[i == 0 ? 0 : i - 1];
    const Vec2 b = points[i + 1 == n ? n - 1 : i + 1];
    headings[i] = std::atan2(b.y - a.y, b.x - a.x);
  }
  return headings;
}

}  // namespace

LaneBuilder::LaneBuilder(RoadLayout* layout, Rng* rng) : layout_(layout), rng_(rng) {
  next_lane_id_ = 100000000 + static_cast<int64_t>(rng_->uniform_int(0, 300000)) * 1000;
  next_area_id_ = 10000000 + static_cast<int64_t>(rng_->uniform_int(0, 9000)) * 1000;
  next_crosswalk_id_ = 10000000 + static_cast<int64_t>(rng_->uniform_int(0, 9000)) * 1000 + 500;
}

int64_t LaneBuilder::next_drivable_area_id() {
  next_area_id_ += rng_->uniform_int(1, 3);
  return next_area_id_;
}

int64_t LaneBuilder::next_crosswalk_id() {
  next_crosswalk_id_ += rng_->uniform_int(1, 4);
  return next_crosswalk_id_;
}

int LaneBuilder::add_lane(std::span<const Vec2> center_L, double width_begin, double width_end,
                          const LaneSpec& spec, std::vector<Vec2> left_boundary_L,
                          std::vector<Vec2> right_boundary_L) {
  JP_CHECK(center_L.size() >= 2, "add_lane needs a centre line");
  SimLane lane;
  next_lane_id_ += rng_->uniform_int(1, 9);
  lane.id = next_lane_id_;
  lane.lane_type = spec.lane_type;
  lane.is_intersection = spec.is_intersection;
  lane.left_mark = spec.left_mark;
  lane.right_mark = spec.right_mark;
  lane.speed_limit = spec.speed_limit;
  lane.center_L = resample_uniform(center_L, kDenseSpacing);
  lane.length = polyline_length(lane.center_L);
  lane.ds = lane.length / static_cast<double>(lane.center_L.size() - 1);
  lane.heading_L = tangent_headings(lane.center_L);
  const size_t n = lane.center_L.size();
  lane.half_width.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / static_cast<double>(n - 1);
    lane.half_width[i] = 0.5 * (width_begin + t * (width_end - width_begin));
  }
  if (left_boundary_L.empty() || right_boundary_L.empty()) {
    std::vector<Vec2> left(n);
    std::vector<Vec2> right(n);
    for (size_t i = 0; i < n; ++i) {
      const Vec2 normal = rot90(unit_from_angle(lane.heading_L[i]));
      left[i] = lane.center_L[i] + lane.half_width[i] * normal;
      right[i] = lane.center_L[i] - lane.half_width[i] * normal;
    }
    auto sparse = [&](const std::vector<Vec2>& dense) {
      const double len = polyline_length(dense);
      int count = std::clamp(static_cast<int>(std::lround(len / 2.5)) + 1, 3, 17);
      count = std::clamp(count + rng_->uniform_int(-1, 1), 2, 17);
      return resample_count(dense, count);
    };
    left_boundary_L = sparse(left);
    right_boundary_L = sparse(right);
  }
  lane.left_boundary_L = std::move(left_boundary_L);
  lane.right_boundary_L = std::move(right_boundary_L);
  layout_->lanes.push_back(std::move(lane));
  return static_cast<int>(layout_->lanes.size()) - 1;
}

void LaneBuilder::connect(int from_lane, int to_lane) {
  auto& from = layout_->lanes[static_cast<size_t>(from_lane)];
  auto& to = layout_->lanes[static_cast<size_t>(to_lane)];
  if (std::find(from.successors.begin(), from.successors.end(), to_lane) == from.successors.end()) {
    from.successors.push_back(to_lane);
  }
  if (std::find(to.predecessors.begin(), to.predecessors.end(), from_lane) ==
      to.predecessors.end()) {
    to.predecessors.push_back(from_lane);
  }
}

Vec2 RefLine::point(double t) const {
  const Vec2 u = unit_from_angle(heading);
  if (std::abs(curvature) < 1e-9) return origin_L + t * u;
  const Vec2 n = rot90(u);
  const double a = curvature * t;
  return origin_L + (std::sin(a) / curvature) * u + ((1.0 - std::cos(a)) / curvature) * n;
}

Vec2 RefLine::offset(double t, double lateral) const {
  return point(t) + lateral * rot90(unit_from_angle(heading_at(t)));
}

RoadLanes build_road(LaneBuilder& builder, const RefLine& ref, std::span<const double> stations,
                     std::span<const LaneSlot> slots) {
  JP_CHECK(stations.size() >= 2, "build_road needs at least one segment");
  const bool curved = std::abs(ref.curvature) > 1e-9;
  RoadLanes road;
  const size_t num_segments = stations.size() - 1;
  road.lanes.resize(num_segments);
  Rng& rng = builder.rng();
  for (size_t seg = 0; seg < num_segments; ++seg) {
    const double t0 = stations[seg];
    const double t1 = stations[seg + 1];
    // Stations of the sparse boundary points: shared by all lanes of the segment so that
    // touching lanes share identical boundary vertices.
    std::vector<double> boundary_t = {t0};
    if (curved) {
      const int pieces = std::max(1, static_cast<int>(std::ceil((t1 - t0) / 8.0)));
      for (int k = 1; k < pieces; ++k) boundary_t.push_back(t0 + (t1 - t0) * k / pieces);
    }
    boundary_t.push_back(t1);
    std::vector<double> dense_t;
    const int dense_pieces = std::max(1, static_cast<int>(std::ceil((t1 - t0) / 2.0)));
    for (int k = 0; k <= dense_pieces; ++k) dense_t.push_back(t0 + (t1 - t0) * k / dense_pieces);

    for (const LaneSlot& slot : slots) {
      std::vector<Vec2> center;
      center.reserve(dense_t.size());
      for (double t : dense_t) center.push_back(ref.offset(t, slot.lateral));
      const double low = slot.lateral - 0.5 * slot.width;
      const double high = slot.lateral + 0.5 * slot.width;
      std::vector<double> bt = boundary_t;
      if (!curved && rng.bernoulli(0.3)) {
        bt.insert(bt.begin() + 1, t0 + (t1 - t0) * rng.uniform(0.2, 0.8));
      }
      std::vector<Vec2> low_line;
      std::vector<Vec2> high_line;
      for (double t : bt) low_line.push_back(ref.offset(t, low));
      for (double t : boundary_t) high_line.push_back(ref.offset(t, high));
      LaneSpec spec;
      spec.lane_type = slot.lane_type;
      spec.speed_limit = slot.speed_limit;
      std::vector<Vec2> left;
      std::vector<Vec2> right;
      if (slot.direction > 0) {
        spec.left_mark = slot.high_mark;
        spec.right_mark = slot.low_mark;
        left = high_line;
        right = low_line;
      } else {
        std::reverse(center.begin(), center.end());
        std::reverse(low_line.begin(), low_line.end());
        std::reverse(high_line.begin(), high_line.end());
        spec.left_mark = slot.low_mark;
        spec.right_mark = slot.high_mark;
        left = low_line;
        right = high_line;
      }
      road.lanes[seg].push_back(builder.add_lane(center, slot.width, slot.width, spec,
                                                 std::move(left), std::move(right)));
    }
  }
  auto& lanes = builder.layout().lanes;
  for (size_t slot = 0; slot < slots.size(); ++slot) {
    for (size_t seg = 0; seg + 1 < num_segments; ++seg) {
      if (slots[slot].direction > 0) {
        builder.connect(road.lanes[seg][slot], road.lanes[seg + 1][slot]);
      } else {
        builder.connect(road.lanes[seg + 1][slot], road.lanes[seg][slot]);
      }
    }
  }
  auto is_motor = [](av2::LaneType type) { return type != av2::LaneType::kBike; };
  for (size_t i = 0; i < slots.size(); ++i) {
    for (size_t j = 0; j < slots.size(); ++j) {
      if (i == j) continue;
      const LaneSlot& low = slots[i];
      const LaneSlot& high = slots[j];
      const double gap = (high.lateral - 0.5 * high.width) - (low.lateral + 0.5 * low.width);
      if (std::abs(gap) > 1e-6) continue;
      // `high` touches `low` on low's +lateral side.
      for (size_t seg = 0; seg < num_segments; ++seg) {
        SimLane& a = lanes[static_cast<size_t>(road.lanes[seg][i])];
        const int b_index = road.lanes[seg][j];
        const bool same = low.direction == high.direction && is_motor(low.lane_type) &&
                          is_motor(high.lane_type);
        if (low.direction > 0) {
          a.left_neighbor = b_index;
          if (same) a.left_same = b_index;
        } else {
          a.right_neighbor = b_index;
          if (same) a.right_same = b_index;
        }
        SimLane& b = lanes[static_cast<size_t>(b_index)];
        const int a_index = road.lanes[seg][i];
        if (high.direction > 0) {
          b.right_neighbor = a_index;
          if (same) b.right_same = a_index;
        } else {
          b.left_neighbor = a_index;
          if (same) b.left_same = a_index;
        }
      }
    }
  }
  return road;
}

std::vector<double> split_stations(double length, double min_len, double max_len, Rng& rng,
                                   double first_len) {
  std::vector<double> stations = {0.0};
  double t = 0.0;
  if (first_len > 0.0 && first_len < length - min_len) {
    t = first_len;
    stations.push_back(t);
  }
  while (length - t > max_len) {
    double piece = rng.uniform(min_len, max_len);
    if (length - t - piece < min_len) piece = (length - t) / 2.0;
    t += piece;
    stations.push_back(t);
  }
  if (length - t > 1e-6) stations.push_back(length);
  else stations.back() = length;
  return stations;
}

}  // namespace jp::synth
