// The AV2 static map of one scenario (`log_map_archive_<id>.json`, av2-spec.md §3).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "jp/av2/types.h"
#include "jp/core/status.h"

namespace jp::av2 {

// NUM_CENTERLINE_INTERP_PTS of the av2 API (av2-spec.md §3.3).
inline constexpr int kNumCenterlinePoints = 10;
// StaticMap::load refuses larger files (real maps are 40-190 KB).
inline constexpr uint64_t kMaxMapFileBytes = uint64_t{256} << 20;
// The parser rejects coordinates of magnitude above kMaxAbsCoordinate_m (types.h).

struct Point3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
  friend bool operator==(const Point3&, const Point3&) = default;
};

struct LaneSegment {
  int64_t id = 0;
  bool is_intersection = false;
  LaneType lane_type = LaneType::kVehicle;
  std::vector<Point3> left_boundary_W;  // along the direction of travel, city frame, m
  std::vector<Point3> right_boundary_W;
  LaneMarkType left_mark_type = LaneMarkType::kUnknown;
  LaneMarkType right_mark_type = LaneMarkType::kUnknown;
  std::vector<int64_t> predecessors;  // may name ids absent from this local map
  std::vector<int64_t> successors;
  std::optional<int64_t> left_neighbor_id;
  std::optional<int64_t> right_neighbor_id;
  std::vector<Point3> json_centerline_W;  // the file's own centerline (ignored by the av2 API)
  friend bool operator==(const LaneSegment&, const LaneSegment&) = default;
};

struct DrivableArea {
  int64_t id = 0;
  std::vector<Point3> boundary_W;  // vertices in order, first not repeated
  friend bool operator==(const DrivableArea&, const DrivableArea&) = default;
};

struct PedestrianCrossing {
  int64_t id = 0;
  std::array<Point3, 2> edge1_W;
  std::array<Point3, 2> edge2_W;
  friend bool operator==(const PedestrianCrossing&, const PedestrianCrossing&) = default;
};

// Centerline as the av2 API computes it (get_lane_segment_centerline, av2-spec.md §3.3).
struct Centerline {
  std::vector<Point3> points_W;  // 10 points (cul-de-sac: as many as the longer boundary, z = 0)
  double width_m = 0.0;          // mean distance between paired boundary points
};

// A parsed map. Every parsed map satisfies: ids unique per element kind, lane boundaries and
// drivable-area boundaries non-empty, all coordinates finite with magnitude <= kMaxAbsCoordinate_m.
class StaticMap {
 public:
  // Parses a log map archive. Errors name the file and the cause.
  static Expected<StaticMap> load(const std::filesystem::path& path);
  // `name` prefixes every error message (normally the file path).
  static Expected<StaticMap> parse(std::string_view json_text, const std::string& name);

  // In file (JSON) order, which is the av2 API's vector_lane_segments order.
  const std::vector<LaneSegment>& lane_segments() const { return lane_segments_; }
  const std::vector<DrivableArea>& drivable_areas() const { return drivable_areas_; }
  const std::vector<PedestrianCrossing>& pedestrian_crossings() const { return crossings_; }

  // Index into lane_segments() of a lane id, or nullopt (dangling references are legal).
  std::optional<size_t> lane_index(int64_t lane_id) const;

  // The av2 API's 10-point centerline of lane_segments()[index]. Throws on a bad index.
  Centerline centerline(size_t index) const;
  // Lane polygon: right boundary, left boundary reversed, first right point again.
  std::vector<Point3> lane_polygon(size_t index) const;
  // Drivable area as the API's `xyz`: the vertices with the first one appended (closed ring).
  std::vector<Point3> drivable_area_polygon(size_t index) const;
  // Crossing polygon as the API's: edge1[0], edge1[1], edge2[1], edge2[0], edge1[0].
  std::vector<Point3> crossing_polygon(size_t index) const;

  // Builds a map from elements (e.g. for the synthetic generator); same validation as parse():
  // an error names the offending element. `name` prefixes error messages.
  static Expected<StaticMap> from_elements(std::vector<DrivableArea> drivable_areas,
                                           std::vector<LaneSegment> lane_segments,
                                           std::vector<PedestrianCrossing> crossings,
                                           const std::string& name);

  // Element-wise equality of the three element lists (the index follows from them).
  friend bool operator==(const StaticMap& a, const StaticMap& b) {
    return a.lane_segments_ == b.lane_segments_ && a.drivable_areas_ == b.drivable_areas_ &&
           a.crossings_ == b.crossings_;
  }

  std::vector<LaneSegment> lane_segments_;
  std::vector<DrivableArea> drivable_areas_;
  std::vector<PedestrianCrossing> crossings_;
  std::unordered_map<int64_t, size_t> lane_index_by_id_;
};

// av2's interp_arc: resamples a polyline to `num_points` points equally spaced in (chordal)
// arc length over all three coordinates. Unlike av2, consecutive duplicate points are dropped
// first (what av2's docstring promises), so a zero-length first or last segment gives finite
// points instead of NaN; a polyline of zero total length gives `num_points` copies of its point.
// Empty input or num_points <= 0 gives an empty result. Coordinates must be finite and within
// kMaxAbsCoordinate_m (as in every parsed map); far larger ones can overflow the squared lengths.
std::vector<Point3> interp_arc(int num_points, const std::vector<Point3>& points);
// av2's compute_midpoint_line with the cul-de-sac branch. An empty boundary gives an empty
// centerline of width 0 (av2 raises; parsed maps never have one).
Centerline compute_midpoint_line(const std::vector<Point3>& left, const std::vector<Point3>& right,
                                 int num_points);

}  // namespace jp::av2
