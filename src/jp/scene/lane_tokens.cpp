#include "jp/scene/lane_tokens.h"

#include <cmath>

#include "jp/core/log.h"
#include "jp/scene/reference_numerics.h"

namespace jp::scene {

namespace {

using numerics::blas_dot2_f64;

// §1.6 mark classes: the reference's two membership lists, everything else "unknown".
int mark_class(av2::LaneMarkType type) {
  switch (type) {
    case av2::LaneMarkType::kDashSolidYellow:
    case av2::LaneMarkType::kDashSolidWhite:
    case av2::LaneMarkType::kDashedWhite:
    case av2::LaneMarkType::kDashedYellow:
    case av2::LaneMarkType::kDoubleDashYellow:
    case av2::LaneMarkType::kDoubleDashWhite:
      return kMarkCrossable;
    case av2::LaneMarkType::kDoubleSolidYellow:
    case av2::LaneMarkType::kDoubleSolidWhite:
    case av2::LaneMarkType::kSolidYellow:
    case av2::LaneMarkType::kSolidWhite:
    case av2::LaneMarkType::kSolidDashWhite:
    case av2::LaneMarkType::kSolidDashYellow:
    case av2::LaneMarkType::kSolidBlue:
      return kMarkNotCrossable;
    case av2::LaneMarkType::kNone:
    case av2::LaneMarkType::kUnknown:
      return kMarkUnknown;
  }
  return kMarkUnknown;
}

int lane_type_index(av2::LaneType type) {
  switch (type) {
    case av2::LaneType::kVehicle:
      return kLaneTypeVehicle;
    case av2::LaneType::kBike:
      return kLaneTypeBike;
    case av2::LaneType::kBus:
      return kLaneTypeBus;
  }
  return kLaneTypeVehicle;
}

// np.linalg.norm of a 2-vector: sqrt(ddot(v, v)), OpenBLAS ddot = fma(v1, v1, v0 * v0).
double norm2(double x, double y) { return std::sqrt(blas_dot2_f64(x, x, y, y)); }

}  // namespace

ShapelyPolyline::ShapelyPolyline(const double* xy, int num_points)
    : xy_(xy), num_points_(num_points) {
  // GEOS Length::ofLine: sequential sum of sqrt(dx * dx + dy * dy).
  for (int i = 1; i < num_points_; ++i) {
    const double dx = xy_[2 * i] - xy_[2 * i - 2];
    const double dy = xy_[2 * i + 1] - xy_[2 * i - 1];
    length_ += std::sqrt(dx * dx + dy * dy);
  }
}

std::array<double, 2> ShapelyPolyline::interpolate(double s) const {
  // GEOS LengthLocationMap::getLocationForward + LinearLocation::getCoordinate.
  if (s < 0.0) s = length_ + s;
  if (s <= 0.0 || num_points_ == 1) return {xy_[0], xy_[1]};
  double total = 0.0;
  for (int i = 0; i + 1 < num_points_; ++i) {
    const double* p0 = xy_ + 2 * i;
    const double* p1 = p0 + 2;
    const double dx = p1[0] - p0[0];
    const double dy = p1[1] - p0[1];
    const double segment_length = std::sqrt(dx * dx + dy * dy);
    if (total + segment_length > s) {
      const double frac = (s - total) / segment_length;
      if (frac <= 0.0) return {p0[0], p0[1]};
      if (frac >= 1.0) return {p1[0], p1[1]};
      return {(p1[0] - p0[0]) * frac + p0[0], (p1[1] - p0[1]) * frac + p0[1]};
    }
    total += segment_length;
  }
  const double* last = xy_ + 2 * (num_points_ - 1);
  return {last[0], last[1]};
}

Status build_lane_tokens(const av2::StaticMap& map, const std::vector<double>& centerlines_xy_W,
                         const std::array<float, 2>& orig_W, const std::array<float, 4>& rot_W,
                         const SceneOptions& options, SimplScene* scene) {
  const auto& segments = map.lane_segments();
  const int num_points = av2::kNumCenterlinePoints;
  const int nodes = options.lane_nodes;
  const int samples = nodes + 1;
  JP_CHECK(centerlines_xy_W.size() == segments.size() * num_points * 2,
           "centerline buffer does not match the map");

  // Pass 1: pieces per segment (the buffers are sized once).
  std::vector<int> pieces(segments.size());
  int num_tokens = 0;
  for (size_t seg = 0; seg < segments.size(); ++seg) {
    const ShapelyPolyline line(&centerlines_xy_W[seg * num_points * 2], num_points);
    // num_segs = max(int(floor(len / SEG_LENGTH)), 1)
    const double ratio = std::floor(line.length() / options.lane_segment_length_m);
    pieces[seg] = ratio >= 1.0 ? static_cast<int>(ratio) : 1;
    num_tokens += pieces[seg];
  }

  scene->num_lanes = num_tokens;
  scene->lane_nodes = nodes;
  scene->map_lane_ids.resize(segments.size());
  scene->lane_token_segment.resize(num_tokens);
  scene->node_ctrs_L.resize(static_cast<size_t>(num_tokens) * nodes * 2);
  scene->node_vecs_L.resize(static_cast<size_t>(num_tokens) * nodes * 2);
  scene->lane_ctrs_S.resize(static_cast<size_t>(num_tokens) * 2);
  scene->lane_vecs_S.resize(static_cast<size_t>(num_tokens) * 2);
  scene->lane_type.assign(static_cast<size_t>(num_tokens) * nodes * kNumLaneTypes, 0);
  scene->intersect.assign(static_cast<size_t>(num_tokens) * nodes, 0);
  scene->cross_left.assign(static_cast<size_t>(num_tokens) * nodes * kNumMarkClasses, 0);
  scene->cross_right.assign(static_cast<size_t>(num_tokens) * nodes * kNumMarkClasses, 0);
  scene->has_left.assign(static_cast<size_t>(num_tokens) * nodes, 0);
  scene->has_right.assign(static_cast<size_t>(num_tokens) * nodes, 0);
  scene->num_degenerate_lane_tokens = 0;

  // The scene frame as the reference applies it to float64 points: orig and rot are float32
  // arrays, upcast by numpy (`(ctrln - orig).dot(rot)`).
  const double ox = orig_W[0], oy = orig_W[1];
  const double r00 = rot_W[0], r01 = rot_W[1], r10 = rot_W[2], r11 = rot_W[3];

  std::vector<double> q(static_cast<size_t>(samples) * 2);  // samples, scene frame
  int token = 0;
  for (size_t seg = 0; seg < segments.size(); ++seg) {
    const av2::LaneSegment& lane = segments[seg];
    scene->map_lane_ids[seg] = lane.id;
    const ShapelyPolyline line(&centerlines_xy_W[seg * num_points * 2], num_points);
    const int num_pieces = pieces[seg];
    const double ds = line.length() / num_pieces;
    const int type_index = lane_type_index(lane.lane_type);
    const int left_class = mark_class(lane.left_mark_type);
    const int right_class = mark_class(lane.right_mark_type);
    const int16_t is_intersection = lane.is_intersection ? 1 : 0;
    const int16_t left = lane.left_neighbor_id.has_value() ? 1 : 0;
    const int16_t right = lane.right_neighbor_id.has_value() ? 1 : 0;

    for (int piece = 0; piece < num_pieces; ++piece, ++token) {
      // np.linspace(s_lb, s_ub, samples): k * step + start, the last one exactly s_ub.
      const double s_lb = piece * ds;
      const double s_ub = (piece + 1) * ds;
      const double step = (s_ub - s_lb) / nodes;
      double anchor_x = 0.0, anchor_y = 0.0;
      for (int k = 0; k < samples; ++k) {
        const double s = k == nodes ? s_ub : k * step + s_lb;
        const auto p = line.interpolate(s);
        const double dx = p[0] - ox;
        const double dy = p[1] - oy;
        q[2 * k] = blas_dot2_f64(dx, r00, dy, r10);
        q[2 * k + 1] = blas_dot2_f64(dx, r01, dy, r11);
        anchor_x += q[2 * k];  // np.mean(axis=0): sequential sum, then divide
        anchor_y += q[2 * k + 1];
      }
      anchor_x /= samples;
      anchor_y /= samples;
      double vx = q[2 * nodes] - q[0];
      double vy = q[2 * nodes + 1] - q[1];
      double length = norm2(vx, vy);
      if (!(length > 0.0) || !std::isfinite(length)) {
        // Quirk 8B.10: the reference stores NaN here. See DegenerateLanePolicy.
        if (options.degenerate_lane_policy == DegenerateLanePolicy::kError) {
          return Status::error("scenario " + scene->scenario_id + ": lane segment " +
                               std::to_string(lane.id) + " piece " + std::to_string(piece) +
                               " has coinciding end points (degenerate lane token)");
        }
        vx = 1.0;
        vy = 0.0;
        length = 1.0;
        for (int k = 0; k < nodes; ++k) {
          const double sx = q[2 * k + 2] - q[2 * k];
          const double sy = q[2 * k + 3] - q[2 * k + 1];
          const double step_length = norm2(sx, sy);
          if (step_length > 0.0 && std::isfinite(step_length)) {
            vx = sx;
            vy = sy;
            length = step_length;
            break;
          }
        }
        ++scene->num_degenerate_lane_tokens;
        log::debug("scenario {}: lane segment {} piece {} is degenerate, direction fallback",
                   scene->scenario_id, lane.id, piece);
      }
      const double ux = vx / length;
      const double uy = vy / length;

      scene->lane_token_segment[token] = static_cast<int64_t>(seg);
      scene->lane_ctrs_S[2 * token] = static_cast<float>(anchor_x);
      scene->lane_ctrs_S[2 * token + 1] = static_cast<float>(anchor_y);
      scene->lane_vecs_S[2 * token] = static_cast<float>(ux);
      scene->lane_vecs_S[2 * token + 1] = static_cast<float>(uy);

      // To the token frame: (q - anchor) . [[ux, -uy], [uy, ux]], then node midpoints/steps.
      double prev_x = 0.0, prev_y = 0.0;
      for (int k = 0; k < samples; ++k) {
        const double dx = q[2 * k] - anchor_x;
        const double dy = q[2 * k + 1] - anchor_y;
        const double rx = blas_dot2_f64(dx, ux, dy, uy);
        const double ry = blas_dot2_f64(dx, -uy, dy, ux);
        if (k > 0) {
          const size_t node = static_cast<size_t>(token) * nodes + (k - 1);
          const float ctr_x = static_cast<float>((prev_x + rx) / 2.0);
          const float ctr_y = static_cast<float>((prev_y + ry) / 2.0);
          const float vec_x = static_cast<float>(rx - prev_x);
          const float vec_y = static_cast<float>(ry - prev_y);
          scene->node_ctrs_L[2 * node] = ctr_x;
          scene->node_ctrs_L[2 * node + 1] = ctr_y;
          scene->node_vecs_L[2 * node] = vec_x;
          scene->node_vecs_L[2 * node + 1] = vec_y;
          scene->lane_type[node * kNumLaneTypes + type_index] = 1;
          scene->intersect[node] = is_intersection;
          scene->cross_left[node * kNumMarkClasses + left_class] = 1;
          scene->cross_right[node * kNumMarkClasses + right_class] = 1;
          scene->has_left[node] = left;
          scene->has_right[node] = right;
        }
        prev_x = rx;
        prev_y = ry;
      }
    }
  }
  return Status::ok();
}

}  // namespace jp::scene
