#include "jp/av2/static_map_writer.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "jp/core/check.h"
#include "jp/core/file_util.h"

namespace jp::av2 {

namespace {

// ordered_json keeps insertion order, so elements stay in the map's order (a plain json object
// would sort the id keys as strings).
using Json = nlohmann::ordered_json;

Json point_json(const Point3& p, bool flat) {
  Json out = Json::object();
  out["x"] = p.x;
  out["y"] = p.y;
  out["z"] = flat ? 0.0 : p.z;
  return out;
}

template <typename Points>
Json points_json(const Points& points, bool flat = false) {
  Json out = Json::array();
  for (const Point3& p : points) out.push_back(point_json(p, flat));
  return out;
}

Json ids_json(const std::vector<int64_t>& ids) {
  Json out = Json::array();
  for (const int64_t id : ids) out.push_back(id);
  return out;
}

Json optional_id_json(const std::optional<int64_t>& id) { return id ? Json(*id) : Json(nullptr); }

// Adds `element` under key str(id); a repeated id would silently overwrite an element.
void add_element(Json& section, int64_t id, Json element, const char* section_name) {
  const size_t before = section.size();
  section[std::to_string(id)] = std::move(element);
  JP_CHECK(section.size() == before + 1, "static_map_to_json: duplicate id ", id, " in ",
           section_name);
}

}  // namespace

std::string static_map_to_json(const StaticMap& map) {
  // Sections are assembled apart and moved in at the end: references into an ordered_json
  // object do not survive later insertions (it is a vector underneath).
  Json areas = Json::object();
  Json lanes = Json::object();
  Json crossings = Json::object();

  for (const DrivableArea& area : map.drivable_areas()) {
    Json element = Json::object();
    element["area_boundary"] = points_json(area.boundary_W);
    element["id"] = area.id;
    add_element(areas, area.id, std::move(element), "drivable_areas");
  }
  for (const LaneSegment& lane : map.lane_segments()) {
    // Field order of the AV2 files (alphabetical).
    Json element = Json::object();
    element["centerline"] = points_json(lane.json_centerline_W, /*flat=*/true);
    element["id"] = lane.id;
    element["is_intersection"] = lane.is_intersection;
    element["lane_type"] = std::string(to_string(lane.lane_type));
    element["left_lane_boundary"] = points_json(lane.left_boundary_W);
    element["left_lane_mark_type"] = std::string(to_string(lane.left_mark_type));
    element["left_neighbor_id"] = optional_id_json(lane.left_neighbor_id);
    element["predecessors"] = ids_json(lane.predecessors);
    element["right_lane_boundary"] = points_json(lane.right_boundary_W);
    element["right_lane_mark_type"] = std::string(to_string(lane.right_mark_type));
    element["right_neighbor_id"] = optional_id_json(lane.right_neighbor_id);
    element["successors"] = ids_json(lane.successors);
    add_element(lanes, lane.id, std::move(element), "lane_segments");
  }
  for (const PedestrianCrossing& crossing : map.pedestrian_crossings()) {
    Json element = Json::object();
    element["edge1"] = points_json(crossing.edge1_W);
    element["edge2"] = points_json(crossing.edge2_W);
    element["id"] = crossing.id;
    add_element(crossings, crossing.id, std::move(element), "pedestrian_crossings");
  }
  Json root = Json::object();
  root["drivable_areas"] = std::move(areas);
  root["lane_segments"] = std::move(lanes);
  root["pedestrian_crossings"] = std::move(crossings);
  // nlohmann prints doubles with Grisu2, whose digits always read back to the same double, and
  // integral doubles with a ".0"; the round-trip test checks this on every shared map.
  return root.dump();
}

Status write_static_map(const StaticMap& map, const std::filesystem::path& path) {
  return write_file_atomic(path, static_map_to_json(map));
}

std::vector<Point3> make_json_centerline(const LaneSegment& lane, double max_spacing_m) {
  JP_CHECK(max_spacing_m > 0.0, "make_json_centerline: max_spacing_m must be positive");
  // interp_arc spaces each boundary's samples evenly in 3-D arc length, so consecutive midpoints
  // are at most (len_left + len_right) / 2 / (n - 1) apart: choose n from that mean length.
  const auto length_m = [](const std::vector<Point3>& points) {
    double sum = 0.0;
    for (size_t i = 1; i < points.size(); ++i) {
      sum += std::sqrt((points[i].x - points[i - 1].x) * (points[i].x - points[i - 1].x) +
                       (points[i].y - points[i - 1].y) * (points[i].y - points[i - 1].y) +
                       (points[i].z - points[i - 1].z) * (points[i].z - points[i - 1].z));
    }
    return sum;
  };
  const double mean_length_m =
      (length_m(lane.left_boundary_W) + length_m(lane.right_boundary_W)) / 2.0;
  const double pieces = std::ceil(mean_length_m / max_spacing_m);
  const int num_points = static_cast<int>(std::clamp(pieces, 1.0, 100000.0)) + 1;
  Centerline fine = compute_midpoint_line(lane.left_boundary_W, lane.right_boundary_W, num_points);
  for (Point3& p : fine.points_W) p.z = 0.0;
  return fine.points_W;
}

}  // namespace jp::av2
