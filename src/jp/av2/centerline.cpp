// The av2 API's centerline routines (av2/geometry/interpolate.py: interp_arc,
// compute_midpoint_line, compute_mid_pivot_arc, compute_lane_width; av2-spec.md §3.3),
// reproduced operation by operation so that results agree with numpy to the last bits where the
// inputs are regular, plus defined results where numpy would produce NaN.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "jp/av2/static_map.h"

namespace jp::av2 {

namespace {

// numpy's pairwise summation (`pairwise_sum` in loops_utils.h.src, PW_BLOCKSIZE 128), which
// np.sum and np.mean use on contiguous float64 arrays. Reproducing the grouping keeps the
// normalisation and the width bit-identical to the reference.
double numpy_pairwise_sum(const double* values, size_t n) {
  if (n < 8) {
    double sum = 0.0;
    for (size_t i = 0; i < n; ++i) sum += values[i];
    return sum;
  }
  if (n <= 128) {
    double r[8];
    for (size_t j = 0; j < 8; ++j) r[j] = values[j];
    size_t i = 8;
    for (; i < n - (n % 8); i += 8) {
      for (size_t j = 0; j < 8; ++j) r[j] += values[i + j];
    }
    double sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) sum += values[i];
    return sum;
  }
  size_t half = n / 2;
  half -= half % 8;
  return numpy_pairwise_sum(values, half) + numpy_pairwise_sum(values + half, n - half);
}

// np.sum as a reduction: the identity 0.0 plus the pairwise sum.
double numpy_sum(const std::vector<double>& values) {
  return 0.0 + numpy_pairwise_sum(values.data(), values.size());
}

// np.linalg.norm(a - b) over the three coordinates, summed in numpy's order.
double distance(const Point3& a, const Point3& b) {
  const double dx = a.x - b.x;
  const double dy = a.y - b.y;
  const double dz = a.z - b.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// compute_mid_pivot_arc: the cul-de-sac ladder whose rungs all share `single`. The API returns
// only x and y of these midpoints (`centerline_pts[:, :2]`), hence z = 0; the width is 3-D.
Centerline mid_pivot_arc(const Point3& single, const std::vector<Point3>& arc) {
  Centerline out;
  out.points_W.reserve(arc.size());
  std::vector<double> widths;
  widths.reserve(arc.size());
  for (const Point3& p : arc) {
    out.points_W.push_back(Point3{(single.x + p.x) / 2.0, (single.y + p.y) / 2.0, 0.0});
    widths.push_back(distance(single, p));
  }
  out.width_m = numpy_sum(widths) / static_cast<double>(widths.size());
  return out;
}

}  // namespace

std::vector<Point3> interp_arc(int num_points, const std::vector<Point3>& points) {
  std::vector<Point3> out;
  if (num_points <= 0 || points.empty()) return out;
  const size_t t = static_cast<size_t>(num_points);
  out.reserve(t);

  // Drop zero-length segments first. av2's docstring promises this but the code does not do it;
  // numpy then divides by zero whenever the first or last segment has length zero (interior
  // zero-length segments are never selected by digitize, so dropping them changes nothing there).
  std::vector<const Point3*> kept;
  std::vector<double> chord_len;
  kept.reserve(points.size());
  chord_len.reserve(points.size());
  kept.push_back(&points[0]);
  for (size_t i = 1; i < points.size(); ++i) {
    const double len = distance(points[i], *kept.back());
    if (len > 0.0) {
      kept.push_back(&points[i]);
      chord_len.push_back(len);
    }
  }
  const size_t n = kept.size();
  if (n == 1) {
    // Zero total length: every arc-length fraction maps to the one point.
    out.assign(t, *kept[0]);
    return out;
  }

  // chordlen / np.sum(chordlen), then cumarc = [0, cumsum(chordlen)] (sequential cumsum).
  const double total = numpy_sum(chord_len);
  std::vector<double> cum_arc(n, 0.0);
  for (size_t j = 0; j + 1 < n; ++j) {
    chord_len[j] = chord_len[j] / total;
    cum_arc[j + 1] = cum_arc[j] + chord_len[j];
  }

  // np.linspace(0, 1, t): i * (1 / (t - 1)) + 0, with the last sample set to exactly 1.
  const double step = t > 1 ? 1.0 / static_cast<double>(t - 1) : 0.0;
  for (size_t i = 0; i < t; ++i) {
    const double s = (t > 1 && i == t - 1) ? 1.0 : static_cast<double>(i) * step + 0.0;
    // np.digitize(s, cumarc) with increasing bins = number of cumarc entries <= s.
    size_t bin =
        static_cast<size_t>(std::upper_bound(cum_arc.begin(), cum_arc.end(), s) - cum_arc.begin());
    // The reference's end clamps, in its order.
    if (bin == 0 || s <= 0.0) bin = 1;
    if (bin >= n || s >= 1.0) bin = n - 1;
    const double u = (s - cum_arc[bin - 1]) / chord_len[bin - 1];
    const Point3& a = *kept[bin - 1];
    const Point3& b = *kept[bin];
    // anchors + (points[tbins] - points[tbins - 1]) * s, as the reference groups it.
    out.push_back(Point3{a.x + (b.x - a.x) * u, a.y + (b.y - a.y) * u, a.z + (b.z - a.z) * u});
  }
  return out;
}

Centerline compute_midpoint_line(const std::vector<Point3>& left, const std::vector<Point3>& right,
                                 int num_points) {
  if (left.empty() || right.empty()) return Centerline{};
  // Cul-de-sac branch: a boundary of a single point (left checked first, as in the reference).
  if (left.size() == 1) return mid_pivot_arc(left[0], right);
  if (right.size() == 1) return mid_pivot_arc(right[0], left);

  const std::vector<Point3> left_even = interp_arc(num_points, left);
  const std::vector<Point3> right_even = interp_arc(num_points, right);
  Centerline out;
  if (left_even.empty()) return out;  // num_points <= 0: nothing to average (numpy gives NaN)
  out.points_W.reserve(left_even.size());
  std::vector<double> widths;
  widths.reserve(left_even.size());
  for (size_t i = 0; i < left_even.size(); ++i) {
    const Point3& l = left_even[i];
    const Point3& r = right_even[i];
    out.points_W.push_back(Point3{(l.x + r.x) / 2.0, (l.y + r.y) / 2.0, (l.z + r.z) / 2.0});
    widths.push_back(distance(l, r));
  }
  // compute_lane_width: np.mean(np.linalg.norm(left_even - right_even, axis=1)).
  out.width_m = numpy_sum(widths) / static_cast<double>(widths.size());
  return out;
}

}  // namespace jp::av2
