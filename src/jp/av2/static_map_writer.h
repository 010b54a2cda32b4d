// Writes a StaticMap in the AV2 `log_map_archive_<id>.json` layout (av2-spec.md §3), for the
// synthetic-data generator and round-trip tests.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "jp/av2/static_map.h"
#include "jp/core/status.h"

namespace jp::av2 {

// The map as AV2 JSON: top-level keys `drivable_areas`, `lane_segments`, `pedestrian_crossings`
// in that order, each an object keyed by str(id) in the map's element order; element fields in
// the files' (alphabetical) order; the lane `centerline` is written 2-D, with z = 0 as in AV2
// files. Doubles are written with digits that read back to the same double, so
// StaticMap::parse(static_map_to_json(m)) == m whenever m's json centerlines have z = 0.
// Output is compact (no spaces). Contract: ids unique per kind (true for every parsed map).
std::string static_map_to_json(const StaticMap& map);

// static_map_to_json written atomically to `path`; errors name the file.
Status write_static_map(const StaticMap& map, const std::filesystem::path& path);

// A centerline for the file's own `centerline` field when making maps: the boundary midpoint
// line (compute_midpoint_line) with points at most max_spacing_m apart in x-y (AV2 files:
// 2..33 points, at most ~2 m apart, endpoints at the boundary-end midpoints), z = 0.
std::vector<Point3> make_json_centerline(const LaneSegment& lane, double max_spacing_m = 2.0);

}  // namespace jp::av2
