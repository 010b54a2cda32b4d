// interp_arc / compute_midpoint_line (av2-spec.md §3.3) on hand-made polylines whose answers
// follow from the definition; the real-map golden comparison is in static_map_test.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "jp/av2/static_map.h"

namespace jp::av2 {
namespace {

void expect_near(const Point3& actual, const Point3& expected, double tol) {
  EXPECT_NEAR(actual.x, expected.x, tol);
  EXPECT_NEAR(actual.y, expected.y, tol);
  EXPECT_NEAR(actual.z, expected.z, tol);
}

void expect_all_finite(const std::vector<Point3>& points) {
  for (const Point3& p : points) {
    EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
        << p.x << " " << p.y << " " << p.z;
  }
}

TEST(InterpArc, UnevenStraightLineGivesEquallySpacedPoints) {
  const std::vector<Point3> line = {{0, 0, 0}, {1, 0, 0}, {2.5, 0, 0}, {10, 0, 0}};
  const auto out = interp_arc(10, line);
  ASSERT_EQ(out.size(), 10u);
  for (int i = 0; i < 10; ++i) expect_near(out[i], {10.0 * i / 9.0, 0, 0}, 1e-12);
  // The ends are the polyline's ends.
  EXPECT_EQ(out.front(), line.front());
  EXPECT_NEAR(out.back().x, 10.0, 1e-14);
}

TEST(InterpArc, ArcLengthIsThreeDimensional) {
  // Lengths 3 (up in z) and 4 (along x): total 7; sample i lies at arc length 7 i / 9.
  const std::vector<Point3> line = {{0, 0, 0}, {0, 0, 3}, {4, 0, 3}};
  const auto out = interp_arc(10, line);
  ASSERT_EQ(out.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    const double arc = 7.0 * i / 9.0;
    const Point3 expected = arc <= 3.0 ? Point3{0, 0, arc} : Point3{arc - 3.0, 0, 3};
    expect_near(out[i], expected, 1e-12);
  }
}

TEST(InterpArc, SampleOnABreakpointUsesTheNextSegment) {
  // Lengths 1 and 2: cumarc = [0, 1/3, 1]; with 4 samples s_1 = 1 * (1/3) lies exactly on the
  // breakpoint, where digitize (right-open bins) picks segment 1 with fraction 0.
  const std::vector<Point3> line = {{0, 0, 0}, {1, 0, 0}, {1, 2, 0}};
  const auto out = interp_arc(4, line);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[1], (Point3{1, 0, 0}));
  expect_near(out[2], {1, 1, 0}, 1e-15);
  expect_near(out[3], {1, 2, 0}, 1e-15);
}

TEST(InterpArc, TwoPointSegment) {
  const auto out = interp_arc(3, {{1, 2, 3}, {3, 6, 9}});
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0], (Point3{1, 2, 3}));
  expect_near(out[1], {2, 4, 6}, 1e-15);
  expect_near(out[2], {3, 6, 9}, 1e-15);
}

// Degenerate inputs. numpy divides by zero when the first or last segment has zero length; we
// drop zero-length segments first (what av2's docstring promises), which leaves regular inputs
// unchanged and gives the obvious answer for degenerate ones.
TEST(InterpArc, DuplicateFirstPointIsDropped) {
  const auto out = interp_arc(10, {{0, 0, 0}, {0, 0, 0}, {9, 0, 0}});
  ASSERT_EQ(out.size(), 10u);
  expect_all_finite(out);
  for (int i = 0; i < 10; ++i) expect_near(out[i], {static_cast<double>(i), 0, 0}, 1e-12);
}

TEST(InterpArc, DuplicateLastPointIsDropped) {
  const auto out = interp_arc(10, {{0, 0, 0}, {9, 0, 0}, {9, 0, 0}});
  ASSERT_EQ(out.size(), 10u);
  expect_all_finite(out);
  for (int i = 0; i < 10; ++i) expect_near(out[i], {static_cast<double>(i), 0, 0}, 1e-12);
}

TEST(InterpArc, InteriorDuplicatesDoNotChangeTheResult) {
  const std::vector<Point3> clean = {{0, 0, 0}, {1, 1, 0}, {3, 1, 1}, {4, 5, 1}};
  const std::vector<Point3> dup = {{0, 0, 0}, {1, 1, 0}, {1, 1, 0},
                                   {1, 1, 0}, {3, 1, 1}, {4, 5, 1}};
  const auto a = interp_arc(10, clean);
  const auto b = interp_arc(10, dup);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]);
}

TEST(InterpArc, ZeroLengthPolylineGivesTheConstantPoint) {
  const Point3 p{5, -2, 7};
  for (const auto& line : {std::vector<Point3>{p}, std::vector<Point3>{p, p, p}}) {
    const auto out = interp_arc(10, line);
    ASSERT_EQ(out.size(), 10u);
    for (const Point3& q : out) EXPECT_EQ(q, p);
  }
}

TEST(InterpArc, EmptyAndSmallCounts) {
  EXPECT_TRUE(interp_arc(10, {}).empty());
  EXPECT_TRUE(interp_arc(0, {{0, 0, 0}, {1, 0, 0}}).empty());
  EXPECT_TRUE(interp_arc(-3, {{0, 0, 0}, {1, 0, 0}}).empty());
  // np.linspace(0, 1, 1) == [0]: the first point.
  const auto one = interp_arc(1, {{2, 0, 0}, {4, 0, 0}});
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0], (Point3{2, 0, 0}));
}

TEST(InterpArc, TinyLastSegmentStaysBounded) {
  // A last segment far below the rounding of the cumulative sum: the clamp to the last segment
  // scales by (1 - c) / d, which must not blow up.
  const auto out = interp_arc(10, {{0, 0, 0}, {1000, 0, 0}, {1000, 1e-150, 0}});
  ASSERT_EQ(out.size(), 10u);
  expect_all_finite(out);
  expect_near(out.back(), {1000, 0, 0}, 1e-9);
}

TEST(MidpointLine, ParallelBoundariesWithDifferentPointCounts) {
  const std::vector<Point3> left = {{0, 1, 0}, {3, 1, 0}, {9, 1, 0}};
  const std::vector<Point3> right = {{0, -1, 0}, {9, -1, 0}};
  const Centerline c = compute_midpoint_line(left, right, 10);
  ASSERT_EQ(c.points_W.size(), 10u);
  for (int i = 0; i < 10; ++i) expect_near(c.points_W[i], {static_cast<double>(i), 0, 0}, 1e-12);
  EXPECT_NEAR(c.width_m, 2.0, 1e-15);
}

TEST(MidpointLine, WidthIncludesHeightDifference) {
  const Centerline c = compute_midpoint_line({{0, 3, 0}, {5, 3, 0}}, {{0, 0, 4}, {5, 0, 4}}, 10);
  ASSERT_EQ(c.points_W.size(), 10u);
  EXPECT_NEAR(c.width_m, 5.0, 1e-15);
  for (const Point3& p : c.points_W) {
    EXPECT_NEAR(p.y, 1.5, 1e-15);
    EXPECT_NEAR(p.z, 2.0, 1e-15);
  }
}

TEST(MidpointLine, CulDeSacLeftSinglePoint) {
  // compute_mid_pivot_arc: one rung per point of the other boundary, x-y only, 3-D width.
  const Point3 pivot{0, 0, 2};
  const std::vector<Point3> arc = {{2, 0, 2}, {0, 4, 2}, {-6, 0, 2}, {0, 0, 5}};
  const Centerline c = compute_midpoint_line({pivot}, arc, 10);
  ASSERT_EQ(c.points_W.size(), arc.size());
  expect_near(c.points_W[0], {1, 0, 0}, 0);
  expect_near(c.points_W[1], {0, 2, 0}, 0);
  expect_near(c.points_W[2], {-3, 0, 0}, 0);
  expect_near(c.points_W[3], {0, 0, 0}, 0);
  EXPECT_DOUBLE_EQ(c.width_m, (2.0 + 4.0 + 6.0 + 3.0) / 4.0);
}

TEST(MidpointLine, CulDeSacRightSinglePoint) {
  const Centerline c = compute_midpoint_line({{2, 0, 0}, {4, 0, 0}, {6, 0, 0}}, {{0, 0, 0}}, 10);
  ASSERT_EQ(c.points_W.size(), 3u);
  expect_near(c.points_W[2], {3, 0, 0}, 0);
  EXPECT_DOUBLE_EQ(c.width_m, 4.0);
}

TEST(MidpointLine, BothSinglePoints) {
  const Centerline c = compute_midpoint_line({{0, 2, 1}}, {{0, 0, 1}}, 10);
  ASSERT_EQ(c.points_W.size(), 1u);
  expect_near(c.points_W[0], {0, 1, 0}, 0);
  EXPECT_DOUBLE_EQ(c.width_m, 2.0);
}

TEST(MidpointLine, EmptyBoundaryGivesEmptyCenterline) {
  const Centerline a = compute_midpoint_line({}, {{0, 0, 0}, {1, 0, 0}}, 10);
  EXPECT_TRUE(a.points_W.empty());
  EXPECT_EQ(a.width_m, 0.0);
  const Centerline b = compute_midpoint_line({{0, 0, 0}, {1, 0, 0}}, {}, 10);
  EXPECT_TRUE(b.points_W.empty());
  const Centerline c = compute_midpoint_line({{0, 0, 0}, {1, 0, 0}}, {{0, 1, 0}, {1, 1, 0}}, 0);
  EXPECT_TRUE(c.points_W.empty());
  EXPECT_EQ(c.width_m, 0.0);
}

TEST(MidpointLine, ZeroLengthBoundaryIsFinite) {
  // A boundary collapsed to one repeated point behaves like the pivot of a cul-de-sac ladder
  // with 10 rungs (not av2's NaN).
  const Centerline c = compute_midpoint_line({{0, 2, 0}, {0, 2, 0}}, {{0, 0, 0}, {9, 0, 0}}, 10);
  ASSERT_EQ(c.points_W.size(), 10u);
  expect_all_finite(c.points_W);
  EXPECT_TRUE(std::isfinite(c.width_m));
  expect_near(c.points_W[0], {0, 1, 0}, 1e-15);
  expect_near(c.points_W[9], {4.5, 1, 0}, 1e-12);
}

TEST(MidpointLine, DuplicateEndPointsAreFinite) {
  const Centerline c = compute_midpoint_line({{0, 1, 0}, {0, 1, 0}, {9, 1, 0}, {9, 1, 0}},
                                             {{0, -1, 0}, {9, -1, 0}, {9, -1, 0}}, 10);
  ASSERT_EQ(c.points_W.size(), 10u);
  expect_all_finite(c.points_W);
  for (int i = 0; i < 10; ++i) expect_near(c.points_W[i], {static_cast<double>(i), 0, 0}, 1e-12);
  EXPECT_NEAR(c.width_m, 2.0, 1e-15);
}

}  // namespace
}  // namespace jp::av2
