// The geometric primitives the plausibility tests rely on (footprint overlap, point in polygon)
// and the portable random generator.
#include "jp/synth/geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "jp/synth/rng.h"

namespace jp::synth {
namespace {

Footprint box(double x, double y, double heading, double length, double width) {
  Footprint f;
  f.center = {x, y};
  f.heading = heading;
  f.half_length = 0.5 * length;
  f.half_width = 0.5 * width;
  return f;
}

Footprint disc(double x, double y, double radius) {
  Footprint f;
  f.center = {x, y};
  f.half_length = radius;
  f.half_width = radius;
  f.is_disc = true;
  return f;
}

TEST(SynthGeometry, BoxesOverlapOnlyWhenTheyTouch) {
  const Footprint car = box(0.0, 0.0, 0.0, 4.6, 1.9);
  EXPECT_TRUE(footprints_overlap(car, box(4.5, 0.0, 0.0, 4.6, 1.9)));
  EXPECT_FALSE(footprints_overlap(car, box(4.7, 0.0, 0.0, 4.6, 1.9)));
  EXPECT_FALSE(footprints_overlap(car, box(0.0, 2.0, 0.0, 4.6, 1.9)));
  // Rotated by 90 degrees: the other box is 1.9 m long along x now.
  EXPECT_FALSE(footprints_overlap(car, box(3.4, 0.0, std::numbers::pi / 2, 4.6, 1.9)));
  EXPECT_TRUE(footprints_overlap(car, box(3.2, 0.0, std::numbers::pi / 2, 4.6, 1.9)));
  // Diagonal boxes whose bounding circles intersect but whose sides do not (separating axis).
  const double d = 0.5 * (4.6 + 1.9) / std::sqrt(2.0) + 0.3;
  EXPECT_FALSE(footprints_overlap(box(0.0, 0.0, std::numbers::pi / 4, 4.6, 1.9),
                                  box(d, -d, std::numbers::pi / 4, 4.6, 1.9)));
}

TEST(SynthGeometry, DiscAgainstBoxIsExactAtTheCorner) {
  const Footprint car = box(0.0, 0.0, 0.0, 4.0, 2.0);
  // The corner is at (2, 1); a disc of radius 0.3 centred 0.29 m from it diagonally touches.
  const double r = 0.3;
  const double k = 0.29 / std::sqrt(2.0);
  EXPECT_TRUE(footprints_overlap(car, disc(2.0 + k, 1.0 + k, r)));
  const double far = 0.31 / std::sqrt(2.0);
  EXPECT_FALSE(footprints_overlap(car, disc(2.0 + far, 1.0 + far, r)));
  EXPECT_TRUE(footprints_overlap(disc(0.0, 0.0, 0.3), disc(0.59, 0.0, 0.3)));
  EXPECT_FALSE(footprints_overlap(disc(0.0, 0.0, 0.3), disc(0.61, 0.0, 0.3)));
}

TEST(SynthGeometry, PointInPolygon) {
  const std::vector<Vec2> l_shape = {{0, 0}, {10, 0}, {10, 2}, {2, 2}, {2, 10}, {0, 10}};
  EXPECT_TRUE(point_in_polygon({1, 1}, l_shape));
  EXPECT_TRUE(point_in_polygon({1, 9}, l_shape));
  EXPECT_FALSE(point_in_polygon({5, 5}, l_shape));
  EXPECT_FALSE(point_in_polygon({-1, 1}, l_shape));
  EXPECT_GT(polygon_signed_area(l_shape), 0.0);
}

TEST(SynthGeometry, WrapAngleStaysInRange) {
  for (double a = -20.0; a <= 20.0; a += 0.37) {
    const double w = wrap_angle(a);
    EXPECT_GE(w, -std::numbers::pi);
    EXPECT_LE(w, std::numbers::pi);
    EXPECT_NEAR(std::cos(w), std::cos(a), 1e-12);
    EXPECT_NEAR(std::sin(w), std::sin(a), 1e-12);
  }
}

TEST(SynthRng, SameSeedSameStreamAndForksDiffer) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    differs |= x != c.next_u64();
  }
  EXPECT_TRUE(differs);
  const Rng parent(7);
  Rng f1 = parent.fork(1), f1_again = parent.fork(1), f2 = parent.fork(2);
  const uint64_t v1 = f1.next_u64();
  EXPECT_EQ(v1, f1_again.next_u64());
  EXPECT_NE(v1, f2.next_u64());
}

TEST(SynthRng, DistributionsRespectTheirRanges) {
  Rng rng(5);
  std::set<int> seen;
  double sum = 0.0, sum_sq = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    const int k = rng.uniform_int(-2, 3);
    ASSERT_GE(k, -2);
    ASSERT_LE(k, 3);
    seen.insert(k);
    const double z = rng.normal();
    sum += z;
    sum_sq += z * z;
  }
  EXPECT_EQ(seen.size(), 6u);
  EXPECT_NEAR(sum / n, 0.0, 0.05);
  EXPECT_NEAR(sum_sq / n, 1.0, 0.05);
}

}  // namespace
}  // namespace jp::synth
