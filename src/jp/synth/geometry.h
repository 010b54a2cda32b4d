// 2-D geometry for the synthetic road layouts: vectors, polylines, polygons, oriented boxes.
// Everything here works in one planar frame (the layout frame `_L` or the city frame `_W`).
#pragma once

#include <cmath>
#include <numbers>
#include <span>
#include <vector>

namespace jp::synth {

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

inline Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
inline Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
inline Vec2 operator*(double k, Vec2 a) { return {k * a.x, k * a.y}; }
inline Vec2 operator*(Vec2 a, double k) { return {k * a.x, k * a.y}; }
inline double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
inline double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
inline double norm(Vec2 a) { return std::sqrt(a.x * a.x + a.y * a.y); }
inline double squared_norm(Vec2 a) { return a.x * a.x + a.y * a.y; }
inline double distance(Vec2 a, Vec2 b) { return norm(a - b); }
// Counter-clockwise perpendicular (the left normal of a direction).
inline Vec2 rot90(Vec2 a) { return {-a.y, a.x}; }
inline Vec2 unit_from_angle(double angle) { return {std::cos(angle), std::sin(angle)}; }
inline Vec2 lerp(Vec2 a, Vec2 b, double t) { return {a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)}; }
inline Vec2 rotate(Vec2 a, double angle) {
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  return {c * a.x - s * a.y, s * a.x + c * a.y};
}

// Wraps an angle to [-pi, pi].
inline double wrap_angle(double angle) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  angle = std::fmod(angle + std::numbers::pi, kTwoPi);
  if (angle < 0.0) angle += kTwoPi;
  const double wrapped = angle - std::numbers::pi;
  return wrapped < -std::numbers::pi ? -std::numbers::pi : wrapped;
}
// Signed smallest difference a - b, in [-pi, pi].
inline double angle_diff(double a, double b) { return wrap_angle(a - b); }

double polyline_length(std::span<const Vec2> points);
// Resamples to n >= 2 points equally spaced in arc length, n = ceil(length / spacing) + 1.
std::vector<Vec2> resample_uniform(std::span<const Vec2> points, double spacing);
// Resamples to exactly num_points points equally spaced in arc length.
std::vector<Vec2> resample_count(std::span<const Vec2> points, int num_points);
// Cubic Bezier sampled at num_points parameter values (uniform in t).
std::vector<Vec2> cubic_bezier(Vec2 p0, Vec2 p1, Vec2 p2, Vec2 p3, int num_points);
// A smooth curve from pose (p0, heading0) to pose (p1, heading1) (cubic Bezier whose handles
// approximate a circular arc for turns and a third of the chord for straight runs).
std::vector<Vec2> connector_curve(Vec2 p0, double heading0, Vec2 p1, double heading1,
                                  double spacing);

double point_segment_distance(Vec2 p, Vec2 a, Vec2 b);
// Even-odd rule; the ring is implicitly closed.
bool point_in_polygon(Vec2 p, std::span<const Vec2> ring);
double polygon_signed_area(std::span<const Vec2> ring);

// A footprint: an oriented rectangle, or a disc when is_disc (radius = half_width).
struct Footprint {
  Vec2 center;
  double heading = 0.0;
  double half_length = 0.0;
  double half_width = 0.0;
  bool is_disc = false;
};
// True when the two footprints intersect (separating-axis test; disc vs. box exact).
bool footprints_overlap(const Footprint& a, const Footprint& b);

}  // namespace jp::synth
