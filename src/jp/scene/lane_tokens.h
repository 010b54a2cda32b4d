// SIMPL lane tokens from the AV2 lane segments (simpl-spec.md §1.6): every centerline is cut
// into max(floor(len / 15 m), 1) pieces of lane_nodes + 1 samples, each piece becomes one token
// with its own frame. Lane geometry is computed in float64 and cast to float32 at the end (§8A.8).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "jp/av2/static_map.h"
#include "jp/core/status.h"
#include "jp/scene/scene_options.h"
#include "jp/scene/simpl_scene.h"

namespace jp::scene {

// A 2-D polyline with shapely/GEOS semantics: `length()` is LineString.length and
// `interpolate(s)` is LineString.interpolate(s) (GEOS LengthIndexedLine::extractPoint), both
// reproduced operation for operation so that the samples are bit-identical.
class ShapelyPolyline {
 public:
  // xy: [num_points, 2]
  ShapelyPolyline(const double* xy, int num_points);
  double length() const { return length_; }
  std::array<double, 2> interpolate(double s) const;

 private:
  const double* xy_;
  int num_points_;
  double length_ = 0.0;
};

// Fills the lane fields of `scene` (map_lane_ids .. has_right, num_lanes, lane_nodes,
// num_degenerate_lane_tokens); lane_features is derived later (derive_model_inputs).
// `centerlines_xy_W`: [S, av2::kNumCenterlinePoints, 2] city frame; orig/rot: the scene frame
// (float32, as the reference passes them).
Status build_lane_tokens(const av2::StaticMap& map, const std::vector<double>& centerlines_xy_W,
                         const std::array<float, 2>& orig_W, const std::array<float, 4>& rot_W,
                         const SceneOptions& options, SimplScene* scene);

}  // namespace jp::scene
