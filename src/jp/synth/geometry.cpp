#include "jp/synth/geometry.h"

#include <algorithm>

#include "jp/core/check.h"

namespace jp::synth {

double polyline_length(std::span<const Vec2> points) {
  double length = 0.0;
  for (size_t i = 1; i < points.size(); ++i) length += distance(points[i - 1], points[i]);
  return length;
}

std::vector<Vec2> resample_count(std::span<const Vec2> points, int num_points) {
  JP_CHECK(points.size() >= 2 && num_points >= 2, "resample_count needs >= 2 points");
  std::vector<double> cumulative(points.size(), 0.0);
  for (size_t i = 1; i < points.size(); ++i) {
    cumulative[i] = cumulative[i - 1] + distance(points[i - 1], points[i]);
  }
  const double total = cumulative.back();
  std::vector<Vec2> out;
  out.reserve(static_cast<size_t>(num_points));
  size_t segment = 1;
  for (int k = 0; k < num_points; ++k) {
    const double target = total * k / (num_points - 1);
    while (segment + 1 < points.size() && cumulative[segment] < target) ++segment;
    const double seg_len = cumulative[segment] - cumulative[segment - 1];
    const double t = seg_len > 0.0 ? (target - cumulative[segment - 1]) / seg_len : 0.0;
    out.push_back(lerp(points[segment - 1], points[segment], std::clamp(t, 0.0, 1.0)));
  }
  out.front() = points.front();
  out.back() = points.back();
  return out;
}

std::vector<Vec2> resample_uniform(std::span<const Vec2> points, double spacing) {
  const double length = polyline_length(points);
  const int n = std::max(2, static_cast<int>(std::ceil(length / spacing - 1e-9)) + 1);
  return resample_count(points, n);
}

std::vector<Vec2> cubic_bezier(Vec2 p0, Vec2 p1, Vec2 p2, Vec2 p3, int num_points) {
  std::vector<Vec2> out;
  out.reserve(static_cast<size_t>(num_points));
  for (int k = 0; k < num_points; ++k) {
    const double t = static_cast<double>(k) / (num_points - 1);
    const double u = 1.0 - t;
    const double b0 = u * u * u;
    const double b1 = 3.0 * u * u * t;
    const double b2 = 3.0 * u * t * t;
    const double b3 = t * t * t;
    out.push_back({b0 * p0.x + b1 * p1.x + b2 * p2.x + b3 * p3.x,
                   b0 * p0.y + b1 * p1.y + b2 * p2.y + b3 * p3.y});
  }
  return out;
}

std::vector<Vec2> connector_curve(Vec2 p0, double heading0, Vec2 p1, double heading1,
                                  double spacing) {
  const double chord = distance(p0, p1);
  const double turn = std::abs(angle_diff(heading1, heading0));
  double handle = chord / 3.0;
  if (turn > 0.2) {
    // Circular-arc approximation: radius from chord and turn angle, handle (4/3) tan(theta/4) R.
    const double radius = chord / (2.0 * std::sin(turn / 2.0));
    handle = (4.0 / 3.0) * std::tan(turn / 4.0) * radius;
  }
  const Vec2 c0 = p0 + handle * unit_from_angle(heading0);
  const Vec2 c1 = p1 - handle * unit_from_angle(heading1);
  const int fine = std::max(8, static_cast<int>(chord * (1.0 + turn) / 0.1));
  const auto dense = cubic_bezier(p0, c0, c1, p1, fine);
  return resample_uniform(dense, spacing);
}

double point_segment_distance(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 ab = b - a;
  const double len2 = squared_norm(ab);
  double t = len2 > 0.0 ? dot(p - a, ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return distance(p, a + t * ab);
}

bool point_in_polygon(Vec2 p, std::span<const Vec2> ring) {
  bool inside = false;
  const size_t n = ring.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2 a = ring[i];
    const Vec2 b = ring[j];
    if ((a.y > p.y) != (b.y > p.y)) {
      const double x_cross = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
      if (p.x < x_cross) inside = !inside;
    }
  }
  return inside;
}

double polygon_signed_area(std::span<const Vec2> ring) {
  double area = 0.0;
  const size_t n = ring.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) area += cross(ring[j], ring[i]);
  return 0.5 * area;
}

namespace {

// Distance from p to an oriented rectangle (0 inside).
double point_box_distance(Vec2 p, const Footprint& box) {
  const Vec2 axis = unit_from_angle(box.heading);
  const Vec2 d = p - box.center;
  const double along = std::abs(dot(d, axis)) - box.half_length;
  const double across = std::abs(cross(axis, d)) - box.half_width;
  const double ox = std::max(along, 0.0);
  const double oy = std::max(across, 0.0);
  return std::hypot(ox, oy);
}

// Half extent of a box projected on a unit axis.
double projected_radius(const Footprint& box, Vec2 axis) {
  const Vec2 u = unit_from_angle(box.heading);
  return box.half_length * std::abs(dot(u, axis)) + box.half_width * std::abs(cross(u, axis));
}

}  // namespace

bool footprints_overlap(const Footprint& a, const Footprint& b) {
  const double reach_a = a.is_disc ? a.half_width : std::hypot(a.half_length, a.half_width);
  const double reach_b = b.is_disc ? b.half_width : std::hypot(b.half_length, b.half_width);
  const Vec2 d = b.center - a.center;
  if (squared_norm(d) >= (reach_a + reach_b) * (reach_a + reach_b)) return false;
  if (a.is_disc && b.is_disc) return true;
  if (a.is_disc) return point_box_distance(a.center, b) < a.half_width;
  if (b.is_disc) return point_box_distance(b.center, a) < b.half_width;
  const Vec2 axes[4] = {unit_from_angle(a.heading), rot90(unit_from_angle(a.heading)),
                        unit_from_angle(b.heading), rot90(unit_from_angle(b.heading))};
  for (const Vec2& axis : axes) {
    if (std::abs(dot(d, axis)) >= projected_radius(a, axis) + projected_radius(b, axis)) {
      return false;
    }
  }
  return true;
}

}  // namespace jp::synth
