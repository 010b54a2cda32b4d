// Parsing of `log_map_archive_<id>.json` (av2-spec.md §3) with simdjson's DOM API, error codes
// only. Acceptance follows the av2 API's loader (ArgoverseStaticMap.from_json): the keys it reads
// are required, others are ignored, and where a JSON object repeats a key the last value wins
// (Python's json module). Every error is one line: "<name>: <json path>: <cause>".
#include "jp/av2/static_map.h"

#include <simdjson.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "jp/core/json_path.h"
#include "jp/core/check.h"
#include "jp/core/file_util.h"

namespace jp::av2 {

namespace {

namespace dom = simdjson::dom;

using json::Failure;
using json::Result;
using json::fail;
using json::index_segment;
using json::under;
using json::quoted;

// "['<key>']".
std::string key_segment(std::string_view key) {
  std::string out = "[";
  out += quoted(key);
  out += ']';
  return out;
}

// Reserves for `count` elements, but never more than a few thousand before the elements have
// been validated: a hostile file of 256 MiB of "{}," must not cost gigabytes up front.
// (simdjson's array/object size() also saturates at 2^24 - 1, so it is only a hint anyway.)
template <typename T>
void reserve_hint(std::vector<T>* out, size_t count) {
  constexpr size_t kMaxReserve = 4096;
  out->reserve(std::min(count, kMaxReserve));
}

std::string field_segment(std::string_view field) {
  std::string out = ".";
  out += field;
  return out;
}

Result parse_coordinate(dom::element value, double* out) {
  double v = 0.0;
  // get_double accepts integer literals too, as Python's float() does.
  if (value.get_double().get(v) != simdjson::SUCCESS) return fail("expected a number");
  if (!std::isfinite(v)) return fail("expected a finite number");
  if (std::abs(v) > kMaxAbsCoordinate_m) {
    return fail("coordinate " + std::to_string(v) + " exceeds the bound of 1e9 m");
  }
  *out = v;
  return std::nullopt;
}

Result parse_point(dom::element value, Point3* out) {
  dom::object object;
  if (value.get_object().get(object) != simdjson::SUCCESS) {
    return fail("expected a point object {\"x\", \"y\", \"z\"}");
  }
  unsigned seen = 0;
  for (dom::key_value_pair field : object) {
    const std::string_view key = field.key;
    if (key.size() != 1) continue;  // extra keys are ignored, as by the API
    double* slot = nullptr;
    unsigned bit = 0;
    switch (key[0]) {
      case 'x':
        slot = &out->x;
        bit = 1;
        break;
      case 'y':
        slot = &out->y;
        bit = 2;
        break;
      case 'z':
        slot = &out->z;
        bit = 4;
        break;
      default:
        continue;
    }
    if (Result r = parse_coordinate(field.value, slot))
      return under(std::move(r), field_segment(key));
    seen |= bit;
  }
  if (seen != 7) {
    // The API builds Point(x=v["x"], y=v["y"], z=v["z"]): all three are required.
    const char* missing = (seen & 1) == 0 ? "x" : (seen & 2) == 0 ? "y" : "z";
    return fail(std::string("missing key '") + missing + "'");
  }
  return std::nullopt;
}

// A polyline: an array of points, non-empty unless allow_empty (the API cannot build the
// centerline or polygon of an empty boundary).
Result parse_points(dom::element value, std::vector<Point3>* out, bool allow_empty = false) {
  dom::array array;
  if (value.get_array().get(array) != simdjson::SUCCESS) return fail("expected an array of points");
  out->clear();
  reserve_hint(out, array.size());
  size_t index = 0;
  for (dom::element element : array) {
    Point3 p;
    if (Result r = parse_point(element, &p)) return under(std::move(r), index_segment(index));
    out->push_back(p);
    ++index;
  }
  if (out->empty() && !allow_empty) return fail("expected at least one point, got an empty array");
  return std::nullopt;
}

// A crossing edge: exactly 2 points (av2-spec.md §3.5; the API's polygon indexes both).
Result parse_edge(dom::element value, std::array<Point3, 2>* out) {
  dom::array array;
  if (value.get_array().get(array) != simdjson::SUCCESS)
    return fail("expected an array of 2 points");
  size_t index = 0;
  for (dom::element element : array) {
    if (index < 2) {
      if (Result r = parse_point(element, &(*out)[index])) {
        return under(std::move(r), index_segment(index));
      }
    }
    ++index;
  }
  if (index != 2) return fail("expected exactly 2 points, got " + std::to_string(index));
  return std::nullopt;
}

Result parse_int64(dom::element value, int64_t* out) {
  if (value.get_int64().get(*out) != simdjson::SUCCESS) return fail("expected a 64-bit integer");
  return std::nullopt;
}

Result parse_optional_id(dom::element value, std::optional<int64_t>* out) {
  if (value.is_null()) {
    out->reset();
    return std::nullopt;
  }
  int64_t id = 0;
  if (value.get_int64().get(id) != simdjson::SUCCESS) return fail("expected an integer or null");
  *out = id;
  return std::nullopt;
}

Result parse_id_list(dom::element value, std::vector<int64_t>* out) {
  dom::array array;
  if (value.get_array().get(array) != simdjson::SUCCESS)
    return fail("expected an array of integers");
  out->clear();
  reserve_hint(out, array.size());
  size_t index = 0;
  for (dom::element element : array) {
    int64_t id = 0;
    if (element.get_int64().get(id) != simdjson::SUCCESS) {
      return under(fail("expected a 64-bit integer"), index_segment(index));
    }
    out->push_back(id);
    ++index;
  }
  return std::nullopt;
}

Result parse_bool(dom::element value, bool* out) {
  if (value.get_bool().get(*out) != simdjson::SUCCESS) return fail("expected true or false");
  return std::nullopt;
}

template <typename Enum>
Result parse_enum(dom::element value, std::optional<Enum> (*parse_name)(std::string_view),
                  const char* what, Enum* out) {
  std::string_view text;
  if (value.get_string().get(text) != simdjson::SUCCESS) return fail("expected a string");
  const std::optional<Enum> parsed = parse_name(text);
  if (!parsed) return fail(std::string("unknown ") + what + " " + quoted(text));
  *out = *parsed;
  return std::nullopt;
}

// Looks a field name up in a table; returns the table size when absent.
template <size_t N>
size_t field_index(const std::array<std::string_view, N>& names, std::string_view key) {
  for (size_t i = 0; i < N; ++i) {
    if (names[i] == key) return i;
  }
  return N;
}

// Reports the first required field (bit set in `required`) not in `seen`.
template <size_t N>
Result check_required(const std::array<std::string_view, N>& names, uint32_t required,
                      uint32_t seen) {
  const uint32_t missing = required & ~seen;
  if (missing == 0) return std::nullopt;
  for (size_t i = 0; i < N; ++i) {
    if ((missing >> i) & 1u) return fail("missing key '" + std::string(names[i]) + "'");
  }
  return std::nullopt;
}

// Lane segment fields (av2-spec.md §3.2), as LaneSegment.from_dict reads them. `centerline`
// is not read by the API, so it is optional here.
enum LaneField : uint32_t {
  kLaneId,
  kLaneIsIntersection,
  kLaneType,
  kLaneLeftBoundary,
  kLaneRightBoundary,
  kLaneLeftMark,
  kLaneRightMark,
  kLanePredecessors,
  kLaneSuccessors,
  kLaneLeftNeighbor,
  kLaneRightNeighbor,
  kLaneCenterline,
  kNumLaneFields,
};
constexpr std::array<std::string_view, kNumLaneFields> kLaneFieldNames = {
    "id",
    "is_intersection",
    "lane_type",
    "left_lane_boundary",
    "right_lane_boundary",
    "left_lane_mark_type",
    "right_lane_mark_type",
    "predecessors",
    "successors",
    "left_neighbor_id",
    "right_neighbor_id",
    "centerline",
};
constexpr uint32_t kRequiredLaneFields = ((1u << kNumLaneFields) - 1) & ~(1u << kLaneCenterline);

Result parse_lane_field(size_t field, dom::element value, LaneSegment* lane) {
  switch (field) {
    case kLaneId:
      return parse_int64(value, &lane->id);
    case kLaneIsIntersection:
      return parse_bool(value, &lane->is_intersection);
    case kLaneType:
      return parse_enum(value, &parse_lane_type, "lane type", &lane->lane_type);
    case kLaneLeftBoundary:
      return parse_points(value, &lane->left_boundary_W);
    case kLaneRightBoundary:
      return parse_points(value, &lane->right_boundary_W);
    case kLaneLeftMark:
      return parse_enum(value, &parse_lane_mark_type, "lane mark type", &lane->left_mark_type);
    case kLaneRightMark:
      return parse_enum(value, &parse_lane_mark_type, "lane mark type", &lane->right_mark_type);
    case kLanePredecessors:
      return parse_id_list(value, &lane->predecessors);
    case kLaneSuccessors:
      return parse_id_list(value, &lane->successors);
    case kLaneLeftNeighbor:
      return parse_optional_id(value, &lane->left_neighbor_id);
    case kLaneRightNeighbor:
      return parse_optional_id(value, &lane->right_neighbor_id);
    case kLaneCenterline:
      // Unused by the API: an empty one is harmless.
      return parse_points(value, &lane->json_centerline_W, /*allow_empty=*/true);
    default:
      return std::nullopt;
  }
}

Result parse_lane(dom::element value, LaneSegment* lane) {
  dom::object object;
  if (value.get_object().get(object) != simdjson::SUCCESS) return fail("expected an object");
  uint32_t seen = 0;
  for (dom::key_value_pair entry : object) {
    const size_t field = field_index(kLaneFieldNames, entry.key);
    if (field == kNumLaneFields) continue;
    if (Result r = parse_lane_field(field, entry.value, lane)) {
      return under(std::move(r), field_segment(kLaneFieldNames[field]));
    }
    seen |= 1u << field;
  }
  return check_required(kLaneFieldNames, kRequiredLaneFields, seen);
}

constexpr std::array<std::string_view, 2> kAreaFieldNames = {"id", "area_boundary"};

Result parse_drivable_area(dom::element value, DrivableArea* area) {
  dom::object object;
  if (value.get_object().get(object) != simdjson::SUCCESS) return fail("expected an object");
  uint32_t seen = 0;
  for (dom::key_value_pair entry : object) {
    const size_t field = field_index(kAreaFieldNames, entry.key);
    Result r;
    if (field == 0) {
      r = parse_int64(entry.value, &area->id);
    } else if (field == 1) {
      r = parse_points(entry.value, &area->boundary_W);
    } else {
      continue;
    }
    if (r) return under(std::move(r), field_segment(kAreaFieldNames[field]));
    seen |= 1u << field;
  }
  return check_required(kAreaFieldNames, 3u, seen);
}

constexpr std::array<std::string_view, 3> kCrossingFieldNames = {"id", "edge1", "edge2"};

Result parse_crossing(dom::element value, PedestrianCrossing* crossing) {
  dom::object object;
  if (value.get_object().get(object) != simdjson::SUCCESS) return fail("expected an object");
  uint32_t seen = 0;
  for (dom::key_value_pair entry : object) {
    const size_t field = field_index(kCrossingFieldNames, entry.key);
    Result r;
    if (field == 0) {
      r = parse_int64(entry.value, &crossing->id);
    } else if (field == 1) {
      r = parse_edge(entry.value, &crossing->edge1_W);
    } else if (field == 2) {
      r = parse_edge(entry.value, &crossing->edge2_W);
    } else {
      continue;
    }
    if (r) return under(std::move(r), field_segment(kCrossingFieldNames[field]));
    seen |= 1u << field;
  }
  return check_required(kCrossingFieldNames, 7u, seen);
}

// One top-level section: an object of elements keyed by id. The key is not checked against the
// element's `id` (the API keys everything by the `id` field), so a mismatch is tolerated.
template <typename T, typename ParseElement>
Result parse_section(dom::element value, ParseElement parse_element, std::vector<T>* out) {
  dom::object object;
  if (value.get_object().get(object) != simdjson::SUCCESS) {
    return fail("expected an object keyed by element id");
  }
  out->clear();
  reserve_hint(out, object.size());
  for (dom::key_value_pair entry : object) {
    T element;
    if (Result r = parse_element(entry.value, &element)) {
      return under(std::move(r), key_segment(entry.key));
    }
    out->push_back(std::move(element));
  }
  return std::nullopt;
}

std::string message(const std::string& name, std::string_view section, const Failure& failure) {
  std::string out = name;
  out += ": ";
  out += section;
  out += failure.path;
  out += ": ";
  out += failure.cause;
  return out;
}

// Ids are unique per element kind (the API stores each kind in a dict keyed by id, where a
// repeated id would silently drop an element).
template <typename T>
Status check_unique_ids(const std::vector<T>& elements, const std::string& name,
                        std::string_view section, std::string_view what) {
  std::vector<std::pair<int64_t, size_t>> ids;
  ids.reserve(elements.size());
  for (size_t i = 0; i < elements.size(); ++i) ids.emplace_back(elements[i].id, i);
  std::sort(ids.begin(), ids.end());
  for (size_t i = 1; i < ids.size(); ++i) {
    if (ids[i].first == ids[i - 1].first) {
      return Status::error(name + ": " + std::string(section) + ": duplicate " + std::string(what) +
                           " id " + std::to_string(ids[i].first) + " (elements " +
                           std::to_string(ids[i - 1].second) + " and " +
                           std::to_string(ids[i].second) + " in order)");
    }
  }
  return Status::ok();
}

// Shared tail of parse() and from_elements(): unique ids, then the lane index.
Expected<StaticMap> finish(StaticMap map, const std::string& name) {
  JP_RETURN_IF_ERROR(
      check_unique_ids(map.drivable_areas_, name, "drivable_areas", "drivable area"));
  JP_RETURN_IF_ERROR(check_unique_ids(map.lane_segments_, name, "lane_segments", "lane"));
  JP_RETURN_IF_ERROR(
      check_unique_ids(map.crossings_, name, "pedestrian_crossings", "pedestrian crossing"));
  map.lane_index_by_id_.reserve(map.lane_segments_.size());
  for (size_t i = 0; i < map.lane_segments_.size(); ++i) {
    map.lane_index_by_id_.emplace(map.lane_segments_[i].id, i);
  }
  return map;
}

// Maps above this size are parsed with a parser of their own, so that the thread's reusable
// parser (about 10 bytes of buffers per input byte) does not keep a huge buffer alive.
// Real maps are below 200 KB.
constexpr size_t kReusableParserMaxBytes = size_t{1} << 20;

Expected<StaticMap> parse_document(dom::parser& parser, std::string_view json_text,
                                   const std::string& name) {
  dom::element root;
  // The (ptr, len) overload copies into a padded buffer owned by the parser.
  if (const auto error = parser.parse(json_text.data(), json_text.size()).get(root)) {
    return Error{name + ": invalid JSON: " + simdjson::error_message(error)};
  }
  dom::object top;
  if (root.get_object().get(top) != simdjson::SUCCESS) {
    return Error{name + ": expected a JSON object at the top level"};
  }
  std::optional<dom::element> areas;
  std::optional<dom::element> lanes;
  std::optional<dom::element> crossings;
  for (dom::key_value_pair entry : top) {
    if (entry.key == "drivable_areas") {
      areas = entry.value;
    } else if (entry.key == "lane_segments") {
      lanes = entry.value;
    } else if (entry.key == "pedestrian_crossings") {
      crossings = entry.value;
    }
  }
  if (!areas) return Error{name + ": missing key 'drivable_areas'"};
  if (!lanes) return Error{name + ": missing key 'lane_segments'"};

  StaticMap map;
  if (Result r = parse_section(*areas, &parse_drivable_area, &map.drivable_areas_)) {
    return Error{message(name, "drivable_areas", *r)};
  }
  if (Result r = parse_section(*lanes, &parse_lane, &map.lane_segments_)) {
    return Error{message(name, "lane_segments", *r)};
  }
  // The API tolerates a missing `pedestrian_crossings` key (it logs and uses none, §3.1).
  if (crossings) {
    if (Result r = parse_section(*crossings, &parse_crossing, &map.crossings_)) {
      return Error{message(name, "pedestrian_crossings", *r)};
    }
  }
  return finish(std::move(map), name);
}

// The checks parse() makes on values, for elements built in code.
Result validate_points(const std::vector<Point3>& points, bool allow_empty) {
  if (points.empty() && !allow_empty) return fail("expected at least one point, got none");
  for (size_t i = 0; i < points.size(); ++i) {
    const Point3& p = points[i];
    const double coords[3] = {p.x, p.y, p.z};
    static constexpr const char* kAxes[3] = {".x", ".y", ".z"};
    for (int axis = 0; axis < 3; ++axis) {
      if (!std::isfinite(coords[axis]) || std::abs(coords[axis]) > kMaxAbsCoordinate_m) {
        return under(fail("expected a finite number of magnitude <= 1e9 m"),
                     index_segment(i) + kAxes[axis]);
      }
    }
  }
  return std::nullopt;
}

std::string id_segment(int64_t id) {
  std::string out = "['";
  out += std::to_string(id);
  out += "']";
  return out;
}

}  // namespace

Expected<StaticMap> StaticMap::load(const std::filesystem::path& path) {
  JP_ASSIGN_OR_RETURN(const std::string text, read_file_text(path, kMaxMapFileBytes));
  return parse(text, path.string());
}

Expected<StaticMap> StaticMap::parse(std::string_view json_text, const std::string& name) {
  if (json_text.size() > kReusableParserMaxBytes) {
    dom::parser parser;
    return parse_document(parser, json_text, name);
  }
  // One parser per thread: its buffers are reused across maps, which is most of the speed.
  thread_local dom::parser parser;
  return parse_document(parser, json_text, name);
}

Expected<StaticMap> StaticMap::from_elements(std::vector<DrivableArea> drivable_areas,
                                             std::vector<LaneSegment> lane_segments,
                                             std::vector<PedestrianCrossing> crossings,
                                             const std::string& name) {
  for (const DrivableArea& area : drivable_areas) {
    if (Result r = validate_points(area.boundary_W, false)) {
      return Error{message(name, "drivable_areas" + id_segment(area.id) + ".area_boundary", *r)};
    }
  }
  for (const LaneSegment& lane : lane_segments) {
    const std::string where = "lane_segments" + id_segment(lane.id);
    if (Result r = validate_points(lane.left_boundary_W, false)) {
      return Error{message(name, where + ".left_lane_boundary", *r)};
    }
    if (Result r = validate_points(lane.right_boundary_W, false)) {
      return Error{message(name, where + ".right_lane_boundary", *r)};
    }
    if (Result r = validate_points(lane.json_centerline_W, true)) {
      return Error{message(name, where + ".centerline", *r)};
    }
  }
  for (const PedestrianCrossing& crossing : crossings) {
    const std::string where = "pedestrian_crossings" + id_segment(crossing.id);
    if (Result r = validate_points({crossing.edge1_W.begin(), crossing.edge1_W.end()}, false)) {
      return Error{message(name, where + ".edge1", *r)};
    }
    if (Result r = validate_points({crossing.edge2_W.begin(), crossing.edge2_W.end()}, false)) {
      return Error{message(name, where + ".edge2", *r)};
    }
  }
  StaticMap map;
  map.drivable_areas_ = std::move(drivable_areas);
  map.lane_segments_ = std::move(lane_segments);
  map.crossings_ = std::move(crossings);
  return finish(std::move(map), name);
}

std::optional<size_t> StaticMap::lane_index(int64_t lane_id) const {
  const auto it = lane_index_by_id_.find(lane_id);
  if (it == lane_index_by_id_.end()) return std::nullopt;
  return it->second;
}

Centerline StaticMap::centerline(size_t index) const {
  JP_CHECK(index < lane_segments_.size(), "lane index ", index, " out of range (",
           lane_segments_.size(), " lanes)");
  const LaneSegment& lane = lane_segments_[index];
  return compute_midpoint_line(lane.left_boundary_W, lane.right_boundary_W, kNumCenterlinePoints);
}

std::vector<Point3> StaticMap::lane_polygon(size_t index) const {
  JP_CHECK(index < lane_segments_.size(), "lane index ", index, " out of range (",
           lane_segments_.size(), " lanes)");
  const LaneSegment& lane = lane_segments_[index];
  // LaneSegment.polygon_boundary: vstack([right, left[::-1], right[0]]).
  std::vector<Point3> polygon;
  polygon.reserve(lane.right_boundary_W.size() + lane.left_boundary_W.size() + 1);
  polygon.insert(polygon.end(), lane.right_boundary_W.begin(), lane.right_boundary_W.end());
  polygon.insert(polygon.end(), lane.left_boundary_W.rbegin(), lane.left_boundary_W.rend());
  if (!lane.right_boundary_W.empty()) polygon.push_back(lane.right_boundary_W.front());
  return polygon;
}

std::vector<Point3> StaticMap::drivable_area_polygon(size_t index) const {
  JP_CHECK(index < drivable_areas_.size(), "drivable area index ", index, " out of range (",
           drivable_areas_.size(), " areas)");
  const DrivableArea& area = drivable_areas_[index];
  // DrivableArea.from_dict appends the first vertex (av2-spec.md §3.4).
  std::vector<Point3> polygon;
  polygon.reserve(area.boundary_W.size() + 1);
  polygon.insert(polygon.end(), area.boundary_W.begin(), area.boundary_W.end());
  if (!area.boundary_W.empty()) polygon.push_back(area.boundary_W.front());
  return polygon;
}

std::vector<Point3> StaticMap::crossing_polygon(size_t index) const {
  JP_CHECK(index < crossings_.size(), "crossing index ", index, " out of range (",
           crossings_.size(), " crossings)");
  const PedestrianCrossing& crossing = crossings_[index];
  // PedestrianCrossing.polygon (av2-spec.md §3.5).
  return {crossing.edge1_W[0], crossing.edge1_W[1], crossing.edge2_W[1], crossing.edge2_W[0],
          crossing.edge1_W[0]};
}

}  // namespace jp::av2
