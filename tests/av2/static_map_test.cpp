// StaticMap parsing, validation, writing and centerlines (av2-spec.md §3): on the shared real
// maps against the golden av2-API centerlines and an independent JSON reader (nlohmann), on
// corrupted copies of them, and on small hand-made maps for each validation rule.
#include "jp/av2/static_map.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "jp/av2/static_map_writer.h"
#include "jp/core/file_util.h"
#include "support/shared_dir.h"

namespace jp::av2 {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

// ---------------------------------------------------------------------------------------------
// Shared files.

struct SharedMap {
  std::string scenario_id;
  fs::path map_path;
  fs::path golden_path;
};

std::vector<SharedMap> shared_maps() {
  std::vector<SharedMap> maps;
  const auto root = testing::shared_dir();
  if (!root) return maps;
  for (const fs::path& dir : testing::shared_scenario_dirs()) {
    const std::string id = dir.filename().string();
    maps.push_back({id, dir / ("log_map_archive_" + id + ".json"),
                    *root / "golden" / "centerlines" / ("map_" + id + ".json")});
  }
  return maps;
}

std::string read_text(const fs::path& path) {
  auto text = read_file_text(path);
  EXPECT_TRUE(text.has_value()) << text.error();
  return text.has_value() ? std::move(text).value() : std::string();
}

Json read_json(const fs::path& path) { return Json::parse(read_text(path)); }

// ---------------------------------------------------------------------------------------------
// Checks.

bool finite(const Point3& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
}

// The invariants every parsed map promises (static_map.h), and that its centerlines and polygons
// are finite and of the documented sizes.
void expect_valid_map(const StaticMap& map) {
  std::set<int64_t> lane_ids;
  for (size_t i = 0; i < map.lane_segments().size(); ++i) {
    const LaneSegment& lane = map.lane_segments()[i];
    ASSERT_TRUE(lane_ids.insert(lane.id).second) << "duplicate lane id " << lane.id;
    ASSERT_FALSE(lane.left_boundary_W.empty());
    ASSERT_FALSE(lane.right_boundary_W.empty());
    ASSERT_EQ(map.lane_index(lane.id), i);
    for (const auto* points :
         {&lane.left_boundary_W, &lane.right_boundary_W, &lane.json_centerline_W}) {
      for (const Point3& p : *points) {
        ASSERT_TRUE(finite(p));
        ASSERT_LE(std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}), kMaxAbsCoordinate_m);
      }
    }
    const Centerline c = map.centerline(i);
    const size_t expected_points =
        (lane.left_boundary_W.size() == 1 || lane.right_boundary_W.size() == 1)
            ? std::max(lane.left_boundary_W.size(), lane.right_boundary_W.size())
            : static_cast<size_t>(kNumCenterlinePoints);
    ASSERT_EQ(c.points_W.size(), expected_points);
    for (const Point3& p : c.points_W) ASSERT_TRUE(finite(p));
    ASSERT_TRUE(std::isfinite(c.width_m));
    ASSERT_EQ(map.lane_polygon(i).size(),
              lane.left_boundary_W.size() + lane.right_boundary_W.size() + 1);
  }
  ASSERT_EQ(map.lane_index_by_id_.size(), map.lane_segments().size());
  std::set<int64_t> area_ids;
  for (size_t i = 0; i < map.drivable_areas().size(); ++i) {
    const DrivableArea& area = map.drivable_areas()[i];
    ASSERT_TRUE(area_ids.insert(area.id).second);
    ASSERT_FALSE(area.boundary_W.empty());
    for (const Point3& p : area.boundary_W) ASSERT_TRUE(finite(p));
    ASSERT_EQ(map.drivable_area_polygon(i).size(), area.boundary_W.size() + 1);
  }
  std::set<int64_t> crossing_ids;
  for (size_t i = 0; i < map.pedestrian_crossings().size(); ++i) {
    const PedestrianCrossing& crossing = map.pedestrian_crossings()[i];
    ASSERT_TRUE(crossing_ids.insert(crossing.id).second);
    for (const Point3& p : map.crossing_polygon(i)) ASSERT_TRUE(finite(p));
  }
}

Point3 point_from(const Json& j) {
  return {j.at("x").get<double>(), j.at("y").get<double>(), j.at("z").get<double>()};
}

std::vector<Point3> points_from(const Json& j) {
  std::vector<Point3> out;
  for (const Json& p : j) out.push_back(point_from(p));
  return out;
}

std::optional<int64_t> optional_id_from(const Json& j) {
  if (j.is_null()) return std::nullopt;
  return j.get<int64_t>();
}

// The map as nlohmann reads the same file: an independent reader of every field.
StaticMap independent_read(const Json& j) {
  StaticMap map;
  for (const auto& [key, value] : j.at("drivable_areas").items()) {
    map.drivable_areas_.push_back(
        {value.at("id").get<int64_t>(), points_from(value.at("area_boundary"))});
  }
  for (const auto& [key, value] : j.at("lane_segments").items()) {
    LaneSegment lane;
    lane.id = value.at("id").get<int64_t>();
    lane.is_intersection = value.at("is_intersection").get<bool>();
    lane.lane_type = parse_lane_type(value.at("lane_type").get<std::string>()).value();
    lane.left_boundary_W = points_from(value.at("left_lane_boundary"));
    lane.right_boundary_W = points_from(value.at("right_lane_boundary"));
    lane.left_mark_type =
        parse_lane_mark_type(value.at("left_lane_mark_type").get<std::string>()).value();
    lane.right_mark_type =
        parse_lane_mark_type(value.at("right_lane_mark_type").get<std::string>()).value();
    lane.predecessors = value.at("predecessors").get<std::vector<int64_t>>();
    lane.successors = value.at("successors").get<std::vector<int64_t>>();
    lane.left_neighbor_id = optional_id_from(value.at("left_neighbor_id"));
    lane.right_neighbor_id = optional_id_from(value.at("right_neighbor_id"));
    lane.json_centerline_W = points_from(value.at("centerline"));
    map.lane_segments_.push_back(std::move(lane));
  }
  for (const auto& [key, value] : j.at("pedestrian_crossings").items()) {
    const auto e1 = points_from(value.at("edge1"));
    const auto e2 = points_from(value.at("edge2"));
    map.crossings_.push_back(
        {value.at("id").get<int64_t>(), {e1.at(0), e1.at(1)}, {e2.at(0), e2.at(1)}});
  }
  return map;
}

// ---------------------------------------------------------------------------------------------
// Real maps.

TEST(StaticMapShared, ParsesLikeAnIndependentReader) {
  JP_REQUIRE_SHARED();
  const auto maps = shared_maps();
  ASSERT_FALSE(maps.empty());
  for (const SharedMap& m : maps) {
    SCOPED_TRACE(m.map_path.string());
    auto map = StaticMap::load(m.map_path);
    ASSERT_TRUE(map.has_value()) << map.error();
    const StaticMap expected = independent_read(read_json(m.map_path));
    EXPECT_EQ(map->lane_segments().size(), expected.lane_segments().size());
    EXPECT_EQ(map->drivable_areas().size(), expected.drivable_areas().size());
    EXPECT_EQ(map->pedestrian_crossings().size(), expected.pedestrian_crossings().size());
    EXPECT_TRUE(*map == expected);
    expect_valid_map(*map);
  }
}

TEST(StaticMapShared, CenterlinesMatchGolden) {
  JP_REQUIRE_SHARED();
  size_t lanes_checked = 0;
  size_t values_bit_exact = 0;
  size_t values_checked = 0;
  double max_diff = 0.0;
  for (const SharedMap& m : shared_maps()) {
    SCOPED_TRACE(m.map_path.string());
    auto map = StaticMap::load(m.map_path);
    ASSERT_TRUE(map.has_value()) << map.error();
    const Json golden = read_json(m.golden_path);
    ASSERT_EQ(golden.at("num_interp_pts").get<int>(), kNumCenterlinePoints);
    const Json& lanes = golden.at("lane_segments");
    ASSERT_EQ(lanes.size(), map->lane_segments().size());
    size_t index = 0;
    for (const auto& [key, value] : lanes.items()) {
      // The golden file lists lanes in the API's vector_lane_segments order.
      ASSERT_EQ(key, std::to_string(map->lane_segments()[index].id));
      const Centerline c = map->centerline(index);
      const Json& xyz = value.at("centerline_xyz");
      ASSERT_EQ(c.points_W.size(), xyz.size()) << "lane " << key;
      for (size_t i = 0; i < xyz.size(); ++i) {
        const double expected[3] = {xyz[i][0].get<double>(), xyz[i][1].get<double>(),
                                    xyz[i][2].get<double>()};
        const double actual[3] = {c.points_W[i].x, c.points_W[i].y, c.points_W[i].z};
        for (int axis = 0; axis < 3; ++axis) {
          EXPECT_NEAR(actual[axis], expected[axis], 1e-9) << "lane " << key << " point " << i;
          max_diff = std::max(max_diff, std::abs(actual[axis] - expected[axis]));
          values_bit_exact += actual[axis] == expected[axis];
          ++values_checked;
        }
      }
      const double width = value.at("lane_width_m").get<double>();
      EXPECT_NEAR(c.width_m, width, 1e-9) << "lane " << key;
      max_diff = std::max(max_diff, std::abs(c.width_m - width));
      values_bit_exact += c.width_m == width;
      ++values_checked;
      ++index;
      ++lanes_checked;
    }
  }
  EXPECT_GT(lanes_checked, 0u);
  std::cout << "[          ] " << lanes_checked << " lanes, " << values_bit_exact << "/"
            << values_checked << " values bit-exact, max |diff| " << max_diff << "\n";
}

TEST(StaticMapShared, ReferenceMapFacts) {
  JP_REQUIRE_SHARED();
  const auto root = testing::shared_dir();
  const fs::path path = *root / "data/av2/0a1e6f0a-1817-4a98-b02e-db8c9327d151" /
                        "log_map_archive_0a1e6f0a-1817-4a98-b02e-db8c9327d151.json";
  auto map = StaticMap::load(path);
  ASSERT_TRUE(map.has_value()) << map.error();
  // av2-spec.md §3.1, §3.2, §3.4.
  ASSERT_EQ(map->drivable_areas().size(), 2u);
  EXPECT_EQ(map->drivable_areas()[0].id, 11055391);
  EXPECT_EQ(map->drivable_areas()[0].boundary_W.size(), 153u);
  EXPECT_EQ(map->drivable_areas()[1].id, 11055393);
  EXPECT_EQ(map->drivable_areas()[1].boundary_W.size(), 105u);
  EXPECT_EQ(map->drivable_area_polygon(0).size(), 154u);
  EXPECT_EQ(map->drivable_area_polygon(0).back(), map->drivable_areas()[0].boundary_W.front());
  EXPECT_EQ(map->lane_segments().size(), 71u);
  EXPECT_EQ(map->pedestrian_crossings().size(), 6u);
  size_t intersections = 0;
  size_t dangling_predecessors = 0;
  size_t dangling_successors = 0;
  size_t boundary_points_min = 1000;
  size_t boundary_points_max = 0;
  for (const LaneSegment& lane : map->lane_segments()) {
    intersections += lane.is_intersection;
    for (const int64_t id : lane.predecessors) dangling_predecessors += !map->lane_index(id);
    for (const int64_t id : lane.successors) dangling_successors += !map->lane_index(id);
    for (const auto* b : {&lane.left_boundary_W, &lane.right_boundary_W}) {
      boundary_points_min = std::min(boundary_points_min, b->size());
      boundary_points_max = std::max(boundary_points_max, b->size());
    }
    for (const Point3& p : lane.json_centerline_W) EXPECT_EQ(p.z, 0.0);
    // Lane graph consistency where both ends exist (§3.2).
    for (const int64_t id : lane.successors) {
      if (const auto next = map->lane_index(id)) {
        const auto& preds = map->lane_segments()[*next].predecessors;
        EXPECT_NE(std::find(preds.begin(), preds.end(), lane.id), preds.end());
      }
    }
  }
  EXPECT_EQ(intersections, 32u);
  EXPECT_EQ(dangling_predecessors, 9u);
  EXPECT_EQ(dangling_successors, 8u);
  EXPECT_EQ(boundary_points_min, 2u);
  EXPECT_EQ(boundary_points_max, 17u);
  // First lane of the file, checked by eye against the JSON.
  const LaneSegment& first = map->lane_segments()[0];
  EXPECT_EQ(first.id, 205119120);
  EXPECT_EQ(first.lane_type, LaneType::kBike);
  EXPECT_EQ(first.left_mark_type, LaneMarkType::kDashedYellow);
  EXPECT_EQ(first.right_mark_type, LaneMarkType::kSolidWhite);
  EXPECT_EQ(first.left_neighbor_id, std::optional<int64_t>(205119290));
  EXPECT_EQ(first.right_neighbor_id, std::nullopt);
  EXPECT_EQ(first.predecessors, std::vector<int64_t>{205119219});
  EXPECT_EQ(first.successors, std::vector<int64_t>{205119659});
  EXPECT_EQ(first.left_boundary_W.size(), 3u);
  EXPECT_EQ(first.right_boundary_W.size(), 5u);
  EXPECT_EQ(first.left_boundary_W[0], (Point3{-439.37, 1317.39, 22.27}));
  EXPECT_EQ(first.json_centerline_W.size(), 18u);
  const auto polygon = map->lane_polygon(0);
  ASSERT_EQ(polygon.size(), 9u);
  EXPECT_EQ(polygon[0], first.right_boundary_W[0]);
  EXPECT_EQ(polygon[4], first.right_boundary_W[4]);
  EXPECT_EQ(polygon[5], first.left_boundary_W[2]);
  EXPECT_EQ(polygon[7], first.left_boundary_W[0]);
  EXPECT_EQ(polygon[8], first.right_boundary_W[0]);
  const PedestrianCrossing& crossing = map->pedestrian_crossings()[0];
  const auto ring = map->crossing_polygon(0);
  ASSERT_EQ(ring.size(), 5u);
  EXPECT_EQ(ring[2], crossing.edge2_W[1]);
  EXPECT_EQ(ring[3], crossing.edge2_W[0]);
  EXPECT_EQ(ring[4], crossing.edge1_W[0]);
}

TEST(StaticMapShared, RoundTripsThroughTheWriter) {
  JP_REQUIRE_SHARED();
  const fs::path dir = testing::make_temp_dir("jp-static-map");
  for (const SharedMap& m : shared_maps()) {
    SCOPED_TRACE(m.map_path.string());
    auto map = StaticMap::load(m.map_path);
    ASSERT_TRUE(map.has_value()) << map.error();
    const std::string text = static_map_to_json(*map);
    auto again = StaticMap::parse(text, "round trip");
    ASSERT_TRUE(again.has_value()) << again.error();
    EXPECT_TRUE(*again == *map);  // every double bit for bit
    // Same JSON document as the original (key order, fields, values), up to whitespace.
    EXPECT_TRUE(Json::parse(text) == read_json(m.map_path));
    const fs::path out = dir / m.map_path.filename();
    ASSERT_TRUE(write_static_map(*map, out).is_ok());
    auto loaded = StaticMap::load(out);
    ASSERT_TRUE(loaded.has_value()) << loaded.error();
    EXPECT_TRUE(*loaded == *map);
  }
}

TEST(StaticMapShared, MadeJsonCenterlinesResembleTheFiles) {
  JP_REQUIRE_SHARED();
  for (const SharedMap& m : shared_maps()) {
    auto map = StaticMap::load(m.map_path);
    ASSERT_TRUE(map.has_value()) << map.error();
    for (const LaneSegment& lane : map->lane_segments()) {
      const auto made = make_json_centerline(lane);
      ASSERT_GE(made.size(), 2u);
      // Endpoints: the boundary-end midpoints, as in the files (<= 0.007 m after rounding).
      EXPECT_NEAR(made.front().x, lane.json_centerline_W.front().x, 0.01);
      EXPECT_NEAR(made.front().y, lane.json_centerline_W.front().y, 0.01);
      EXPECT_NEAR(made.back().x, lane.json_centerline_W.back().x, 0.01);
      EXPECT_NEAR(made.back().y, lane.json_centerline_W.back().y, 0.01);
      for (size_t i = 1; i < made.size(); ++i) {
        EXPECT_LE(std::hypot(made[i].x - made[i - 1].x, made[i].y - made[i - 1].y), 2.0 + 1e-9);
        EXPECT_EQ(made[i].z, 0.0);
      }
    }
  }
}

// Every truncation and byte replacement gives an error naming the file, or a valid map.
void expect_error_or_valid(const std::string& text, const std::string& name, size_t* errors) {
  auto map = StaticMap::parse(text, name);
  if (map.has_value()) {
    expect_valid_map(*map);
  } else {
    ++*errors;
    ASSERT_EQ(map.error().rfind(name + ": ", 0), 0u) << map.error();
    ASSERT_EQ(map.error().find('\n'), std::string::npos) << map.error();
  }
}

TEST(StaticMapShared, CorruptedFilesFailCleanly) {
  JP_REQUIRE_SHARED();
  static constexpr unsigned char kReplacements[] = {'"', '{', '}', '[', ']', ',', ':',  '0',  '9',
                                                    'e', '-', '.', 'n', ' ', 'x', 0x00, 0xFF, 0xC3};
  size_t cases = 0;
  size_t errors = 0;
  for (const SharedMap& m : shared_maps()) {
    const std::string original = read_text(m.map_path);
    const std::string name = m.map_path.string();
    ASSERT_GT(original.size(), 1000u);
    // Truncations: every offset near both ends, and evenly spaced ones in between.
    std::vector<size_t> cuts;
    for (size_t i = 0; i < 48; ++i) cuts.push_back(i);
    for (size_t i = 0; i < 200; ++i) cuts.push_back(original.size() * i / 200);
    for (size_t i = 1; i <= 48; ++i) cuts.push_back(original.size() - i);
    for (const size_t cut : cuts) {
      expect_error_or_valid(original.substr(0, cut), name, &errors);
      ++cases;
    }
    // Byte replacements at deterministic pseudo-random positions (64-bit LCG).
    uint64_t state = 0x9E3779B97F4A7C15ull;
    for (size_t i = 0; i < 600; ++i) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      const size_t pos = static_cast<size_t>(state >> 33) % original.size();
      std::string mutated = original;
      if (i % 4 == 0) {
        mutated[pos] = static_cast<char>(mutated[pos] ^ (1u << (i / 4 % 8)));
      } else {
        mutated[pos] = static_cast<char>(kReplacements[i % sizeof(kReplacements)]);
      }
      expect_error_or_valid(mutated, name, &errors);
      ++cases;
    }
  }
  // Most corruptions must be caught (a flipped digit legitimately still parses).
  EXPECT_GT(errors, cases / 2);
}

// ---------------------------------------------------------------------------------------------
// Hand-made maps, one rule at a time.

Json point_json(double x, double y, double z) { return Json{{"x", x}, {"y", y}, {"z", z}}; }

Json small_map() {
  Json lane = Json::object();
  lane["centerline"] = Json::array({point_json(0, 0, 0), point_json(10, 0, 0)});
  lane["id"] = 101;
  lane["is_intersection"] = false;
  lane["lane_type"] = "VEHICLE";
  lane["left_lane_boundary"] = Json::array({point_json(0, 1.5, 1), point_json(10, 1.5, 1)});
  lane["left_lane_mark_type"] = "DASHED_WHITE";
  lane["left_neighbor_id"] = nullptr;
  lane["predecessors"] = Json::array({7});
  lane["right_lane_boundary"] =
      Json::array({point_json(0, -1.5, 1), point_json(4, -1.5, 1), point_json(10, -1.5, 1)});
  lane["right_lane_mark_type"] = "SOLID_WHITE";
  lane["right_neighbor_id"] = 102;
  lane["successors"] = Json::array({102, 999});
  Json lane2 = lane;
  lane2["id"] = 102;
  lane2["predecessors"] = Json::array({101});
  lane2["successors"] = Json::array();
  lane2["right_neighbor_id"] = nullptr;
  lane2["left_neighbor_id"] = 101;
  lane2["is_intersection"] = true;
  lane2["lane_type"] = "BIKE";
  Json map = Json::object();
  map["drivable_areas"] = Json::object();
  map["drivable_areas"]["5"] =
      Json{{"area_boundary",
            Json::array({point_json(0, 0, 0), point_json(1, 0, 0), point_json(1, 1, 0)})},
           {"id", 5}};
  map["lane_segments"] = Json::object();
  map["lane_segments"]["101"] = lane;
  map["lane_segments"]["102"] = lane2;
  map["pedestrian_crossings"] = Json::object();
  map["pedestrian_crossings"]["9"] =
      Json{{"edge1", Json::array({point_json(0, 0, 0), point_json(0, 5, 0)})},
           {"edge2", Json::array({point_json(2, 0, 0), point_json(2, 5, 0)})},
           {"id", 9}};
  return map;
}

const std::string kName = "maps/test_map.json";

Expected<StaticMap> parse_json(const Json& j) { return StaticMap::parse(j.dump(), kName); }

// The parse fails with exactly "<kName>: <expected>".
void expect_text_error(const std::string& text, const std::string& expected) {
  auto map = StaticMap::parse(text, kName);
  ASSERT_FALSE(map.has_value()) << "parsed: " << text.substr(0, 200);
  EXPECT_EQ(map.error(), kName + ": " + expected);
}
void expect_error(const Json& j, const std::string& expected) {
  expect_text_error(j.dump(), expected);
}

// The parse fails with a message that starts with "<kName>: <prefix>".
void expect_error_prefix(const std::string& text, const std::string& prefix) {
  auto map = StaticMap::parse(text, kName);
  ASSERT_FALSE(map.has_value()) << "parsed: " << text.substr(0, 200);
  EXPECT_EQ(map.error().rfind(kName + ": " + prefix, 0), 0u) << map.error();
}

TEST(StaticMapParse, SmallMapAllFields) {
  auto map = parse_json(small_map());
  ASSERT_TRUE(map.has_value()) << map.error();
  expect_valid_map(*map);
  ASSERT_EQ(map->lane_segments().size(), 2u);
  const LaneSegment& a = map->lane_segments()[0];
  EXPECT_EQ(a.id, 101);
  EXPECT_FALSE(a.is_intersection);
  EXPECT_EQ(a.lane_type, LaneType::kVehicle);
  EXPECT_EQ(a.left_mark_type, LaneMarkType::kDashedWhite);
  EXPECT_EQ(a.right_mark_type, LaneMarkType::kSolidWhite);
  EXPECT_EQ(a.left_neighbor_id, std::nullopt);
  EXPECT_EQ(a.right_neighbor_id, std::optional<int64_t>(102));
  EXPECT_EQ(a.predecessors, std::vector<int64_t>{7});
  EXPECT_EQ(a.successors, (std::vector<int64_t>{102, 999}));
  EXPECT_EQ(a.right_boundary_W[1], (Point3{4, -1.5, 1}));
  EXPECT_EQ(a.json_centerline_W.size(), 2u);
  const LaneSegment& b = map->lane_segments()[1];
  EXPECT_TRUE(b.is_intersection);
  EXPECT_EQ(b.lane_type, LaneType::kBike);
  EXPECT_EQ(map->lane_index(102), std::optional<size_t>(1));
  EXPECT_EQ(map->lane_index(999), std::nullopt);  // dangling successor: legal
  const Centerline c = map->centerline(0);
  ASSERT_EQ(c.points_W.size(), 10u);
  EXPECT_NEAR(c.points_W[9].x, 10.0, 1e-12);
  EXPECT_NEAR(c.points_W[3].y, 0.0, 1e-12);
  EXPECT_NEAR(c.points_W[3].z, 1.0, 1e-12);
  EXPECT_NEAR(c.width_m, 3.0, 1e-12);
  ASSERT_EQ(map->drivable_areas().size(), 1u);
  EXPECT_EQ(map->drivable_areas()[0].id, 5);
  ASSERT_EQ(map->pedestrian_crossings().size(), 1u);
  EXPECT_EQ(map->pedestrian_crossings()[0].edge2_W[1], (Point3{2, 5, 0}));
  EXPECT_THROW(map->centerline(2), ContractError);
  EXPECT_THROW(map->lane_polygon(2), ContractError);
}

TEST(StaticMapParse, RoundTripOfHandMadeMap) {
  auto map = parse_json(small_map());
  ASSERT_TRUE(map.has_value()) << map.error();
  auto again = StaticMap::parse(static_map_to_json(*map), kName);
  ASSERT_TRUE(again.has_value()) << again.error();
  EXPECT_TRUE(*again == *map);
  EXPECT_TRUE(Json::parse(static_map_to_json(*map)) == small_map());
}

TEST(StaticMapParse, DoublesRoundTripBitForBit) {
  // Values whose shortest decimal forms are long or unusual.
  const std::vector<double> values = {0.1,
                                      1.0 / 3.0,
                                      -438.53,
                                      1e-300,
                                      5e-324,
                                      123456789.123456789,
                                      -0.0,
                                      2.0,
                                      999999999.99999988,
                                      0.30000000000000004,
                                      kMaxAbsCoordinate_m,
                                      -kMaxAbsCoordinate_m,
                                      1e-7};
  std::vector<Point3> points;
  for (const double v : values) points.push_back({v, -v, v / 7.0});
  LaneSegment lane;
  lane.id = 1;
  lane.left_boundary_W = points;
  lane.right_boundary_W = points;
  lane.json_centerline_W = {{0.1, 0.2, 0.0}};
  auto map = StaticMap::from_elements({DrivableArea{2, points}}, {lane}, {}, kName);
  ASSERT_TRUE(map.has_value()) << map.error();
  auto again = StaticMap::parse(static_map_to_json(*map), kName);
  ASSERT_TRUE(again.has_value()) << again.error();
  ASSERT_TRUE(*again == *map);
  for (size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(std::signbit(again->lane_segments()[0].left_boundary_W[i].x),
              std::signbit(points[i].x));
  }
}

TEST(StaticMapParse, WriterLayout) {
  auto map = parse_json(small_map());
  ASSERT_TRUE(map.has_value()) << map.error();
  const Json j = Json::parse(static_map_to_json(*map));
  std::vector<std::string> top;
  for (const auto& [key, value] : j.items()) top.push_back(key);
  EXPECT_EQ(top,
            (std::vector<std::string>{"drivable_areas", "lane_segments", "pedestrian_crossings"}));
  std::vector<std::string> fields;
  for (const auto& [key, value] : j["lane_segments"]["101"].items()) fields.push_back(key);
  EXPECT_EQ(fields,
            (std::vector<std::string>{"centerline", "id", "is_intersection", "lane_type",
                                      "left_lane_boundary", "left_lane_mark_type",
                                      "left_neighbor_id", "predecessors", "right_lane_boundary",
                                      "right_lane_mark_type", "right_neighbor_id", "successors"}));
  // Element order is the map's order, not string order of the keys.
  LaneSegment late = map->lane_segments()[0];
  late.id = 20;
  LaneSegment early = map->lane_segments()[1];
  early.id = 100;
  late.right_neighbor_id = 100;
  auto reordered = StaticMap::from_elements({}, {early, late}, {}, kName);
  ASSERT_TRUE(reordered.has_value()) << reordered.error();
  const Json k = Json::parse(static_map_to_json(*reordered));
  EXPECT_EQ(k["lane_segments"].begin().key(), "100");
  EXPECT_TRUE(k["pedestrian_crossings"].is_object());
  // The file centerline is written 2-D.
  LaneSegment raised = map->lane_segments()[0];
  raised.json_centerline_W = {{1, 2, 3}, {4, 5, 6}};
  auto with_z = StaticMap::from_elements({}, {raised}, {}, kName);
  ASSERT_TRUE(with_z.has_value()) << with_z.error();
  const Json l = Json::parse(static_map_to_json(*with_z));
  EXPECT_EQ(l["lane_segments"]["101"]["centerline"][1]["z"].get<double>(), 0.0);
  EXPECT_EQ(l["lane_segments"]["101"]["left_lane_boundary"][1]["z"].get<double>(), 1.0);
}

TEST(StaticMapParse, MissingPedestrianCrossingsIsTolerated) {
  Json j = small_map();
  j.erase("pedestrian_crossings");
  auto map = parse_json(j);
  ASSERT_TRUE(map.has_value()) << map.error();
  EXPECT_TRUE(map->pedestrian_crossings().empty());
  EXPECT_EQ(map->lane_segments().size(), 2u);
}

TEST(StaticMapParse, MissingTopLevelKeys) {
  Json j = small_map();
  j.erase("lane_segments");
  expect_error(j, "missing key 'lane_segments'");
  j = small_map();
  j.erase("drivable_areas");
  expect_error(j, "missing key 'drivable_areas'");
}

TEST(StaticMapParse, EveryRequiredLaneFieldIsRequired) {
  for (const std::string field :
       {"id", "is_intersection", "lane_type", "left_lane_boundary", "right_lane_boundary",
        "left_lane_mark_type", "right_lane_mark_type", "predecessors", "successors",
        "left_neighbor_id", "right_neighbor_id"}) {
    Json j = small_map();
    j["lane_segments"]["102"].erase(field);
    expect_error(j, "lane_segments['102']: missing key '" + field + "'");
  }
  // The API ignores the file's centerline, so it may be absent or empty.
  Json j = small_map();
  j["lane_segments"]["101"].erase("centerline");
  j["lane_segments"]["102"]["centerline"] = Json::array();
  auto map = parse_json(j);
  ASSERT_TRUE(map.has_value()) << map.error();
  EXPECT_TRUE(map->lane_segments()[0].json_centerline_W.empty());
}

TEST(StaticMapParse, OtherRequiredFields) {
  Json j = small_map();
  j["drivable_areas"]["5"].erase("area_boundary");
  expect_error(j, "drivable_areas['5']: missing key 'area_boundary'");
  j = small_map();
  j["drivable_areas"]["5"].erase("id");
  expect_error(j, "drivable_areas['5']: missing key 'id'");
  for (const std::string field : {"id", "edge1", "edge2"}) {
    j = small_map();
    j["pedestrian_crossings"]["9"].erase(field);
    expect_error(j, "pedestrian_crossings['9']: missing key '" + field + "'");
  }
  j = small_map();
  j["lane_segments"]["101"]["left_lane_boundary"][1].erase("z");
  expect_error(j, "lane_segments['101'].left_lane_boundary[1]: missing key 'z'");
}

TEST(StaticMapParse, WrongTypes) {
  struct Case {
    const char* field;
    Json value;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"id", "101", "lane_segments['101'].id: expected a 64-bit integer"},
      {"id", 101.0, "lane_segments['101'].id: expected a 64-bit integer"},
      {"id", 18446744073709551615ull, "lane_segments['101'].id: expected a 64-bit integer"},
      {"is_intersection", 0, "lane_segments['101'].is_intersection: expected true or false"},
      {"lane_type", 1, "lane_segments['101'].lane_type: expected a string"},
      {"lane_type", "CAR", "lane_segments['101'].lane_type: unknown lane type 'CAR'"},
      {"lane_type", "vehicle", "lane_segments['101'].lane_type: unknown lane type 'vehicle'"},
      {"left_lane_mark_type", "PINK",
       "lane_segments['101'].left_lane_mark_type: unknown lane mark type 'PINK'"},
      {"right_lane_mark_type", nullptr,
       "lane_segments['101'].right_lane_mark_type: expected a string"},
      {"left_lane_boundary", Json::object(),
       "lane_segments['101'].left_lane_boundary: expected an array of points"},
      {"left_lane_boundary", Json::array(),
       "lane_segments['101'].left_lane_boundary: expected at least one point, got an empty array"},
      {"right_lane_boundary", Json::array({point_json(0, 0, 0), Json::array({1, 2, 3})}),
       "lane_segments['101'].right_lane_boundary[1]: expected a point object {\"x\", \"y\", "
       "\"z\"}"},
      {"right_lane_boundary", Json::array({Json{{"x", 0}, {"y", "1"}, {"z", 0}}}),
       "lane_segments['101'].right_lane_boundary[0].y: expected a number"},
      {"predecessors", 5, "lane_segments['101'].predecessors: expected an array of integers"},
      {"successors", Json::array({1, "2"}),
       "lane_segments['101'].successors[1]: expected a 64-bit integer"},
      {"left_neighbor_id", "7",
       "lane_segments['101'].left_neighbor_id: expected an integer or null"},
      {"right_neighbor_id", 1.5,
       "lane_segments['101'].right_neighbor_id: expected an integer or null"},
      {"centerline", nullptr, "lane_segments['101'].centerline: expected an array of points"},
  };
  for (const Case& c : cases) {
    Json j = small_map();
    j["lane_segments"]["101"][c.field] = c.value;
    expect_error(j, c.message);
  }
  Json j = small_map();
  j["lane_segments"] = Json::array();
  expect_error(j, "lane_segments: expected an object keyed by element id");
  j = small_map();
  j["lane_segments"]["101"] = 3;
  expect_error(j, "lane_segments['101']: expected an object");
  j = small_map();
  j["pedestrian_crossings"]["9"]["edge1"].push_back(point_json(1, 1, 1));
  expect_error(j, "pedestrian_crossings['9'].edge1: expected exactly 2 points, got 3");
  j = small_map();
  j["pedestrian_crossings"]["9"]["edge2"].erase(1);
  expect_error(j, "pedestrian_crossings['9'].edge2: expected exactly 2 points, got 1");
  j = small_map();
  j["drivable_areas"]["5"]["area_boundary"] = Json::array();
  expect_error(
      j, "drivable_areas['5'].area_boundary: expected at least one point, got an empty array");
  expect_text_error("[1, 2]", "expected a JSON object at the top level");
  expect_text_error("\"text\"", "expected a JSON object at the top level");
}

TEST(StaticMapParse, MessageNamesFileAndPathExactly) {
  Json j = small_map();
  j["lane_segments"]["101"]["left_lane_boundary"] = 17;
  auto map = parse_json(j);
  ASSERT_FALSE(map.has_value());
  EXPECT_EQ(
      map.error(),
      "maps/test_map.json: lane_segments['101'].left_lane_boundary: expected an array of points");
}

TEST(StaticMapParse, NonFiniteAndHugeNumbers) {
  const std::string base = small_map().dump();
  const std::string target = "\"x\":4.0";  // right boundary point 1 of lane 101
  ASSERT_NE(base.find(target), std::string::npos);
  auto with_x = [&](const std::string& literal) {
    std::string text = base;
    text.replace(text.find(target), target.size(), "\"x\":" + literal);
    return text;
  };
  // 1e999 overflows a double: simdjson refuses it as a number.
  expect_error_prefix(with_x("1e999"), "invalid JSON: ");
  expect_error_prefix(with_x("-1e999"), "invalid JSON: ");
  expect_error_prefix(with_x("NaN"), "invalid JSON: ");
  expect_error_prefix(with_x("Infinity"), "invalid JSON: ");
  expect_text_error(
      with_x("1e10"),
      "lane_segments['101'].right_lane_boundary[1].x: coordinate 10000000000.000000 exceeds "
      "the bound of 1e9 m");
  auto ok = StaticMap::parse(with_x("4"), kName);  // integer literal for a coordinate
  ASSERT_TRUE(ok.has_value()) << ok.error();
  EXPECT_EQ(ok->lane_segments()[0].right_boundary_W[1].x, 4.0);
}

TEST(StaticMapParse, MalformedText) {
  expect_error_prefix("", "invalid JSON: ");
  expect_error_prefix("   ", "invalid JSON: ");
  expect_error_prefix("{", "invalid JSON: ");
  expect_error_prefix("{\"drivable_areas\": {}, \"lane_segments\": {}", "invalid JSON: ");
  expect_error_prefix("{\"drivable_areas\": {}, \"lane_segments\": {}} trailing", "invalid JSON: ");
  std::string text = small_map().dump();
  // Non-UTF-8 bytes inside a string and outside.
  std::string bad = text;
  bad.replace(bad.find("VEHICLE"), 1, "\xC3\x28");
  expect_error_prefix(bad, "invalid JSON: ");
  bad = text;
  bad.insert(1, "\xFF");
  expect_error_prefix(bad, "invalid JSON: ");
  // An embedded NUL.
  bad = text;
  bad[bad.find("VEHICLE")] = '\0';
  expect_error_prefix(bad, "");
}

TEST(StaticMapParse, EmptySectionsAreAValidMap) {
  auto map = StaticMap::parse(R"({"drivable_areas": {}, "lane_segments": {}})", kName);
  ASSERT_TRUE(map.has_value()) << map.error();
  EXPECT_TRUE(map->lane_segments().empty());
  EXPECT_TRUE(map->drivable_areas().empty());
}

TEST(StaticMapParse, KeyIdMismatchIsToleratedAndTheIdFieldWins) {
  Json j = small_map();
  Json lane = j["lane_segments"]["102"];
  j["lane_segments"].erase("102");
  j["lane_segments"]["not-an-id"] = lane;
  auto map = parse_json(j);
  ASSERT_TRUE(map.has_value()) << map.error();
  EXPECT_EQ(map->lane_segments()[1].id, 102);
  EXPECT_EQ(map->lane_index(102), std::optional<size_t>(1));
}

TEST(StaticMapParse, DuplicateIds) {
  Json j = small_map();
  j["lane_segments"]["102"]["id"] = 101;
  expect_error(j, "lane_segments: duplicate lane id 101 (elements 0 and 1 in order)");
  // The same key twice in the JSON text (simdjson keeps both): also a duplicate lane.
  std::string text = small_map().dump();
  const std::string lanes_key = "\"lane_segments\":{";
  const size_t start = text.find(lanes_key) + lanes_key.size();
  const size_t end = text.find(",\"102\":", start);
  const std::string first_lane = text.substr(start, end - start);
  text.insert(start, first_lane + ",");
  expect_text_error(text, "lane_segments: duplicate lane id 101 (elements 0 and 1 in order)");
  j = small_map();
  j["pedestrian_crossings"]["10"] = j["pedestrian_crossings"]["9"];
  expect_error(
      j, "pedestrian_crossings: duplicate pedestrian crossing id 9 (elements 0 and 1 in order)");
  j = small_map();
  j["drivable_areas"]["6"] = j["drivable_areas"]["5"];
  expect_error(j, "drivable_areas: duplicate drivable area id 5 (elements 0 and 1 in order)");
}

TEST(StaticMapParse, RepeatedFieldLastWinsAndExtraKeysAreIgnored) {
  std::string text = small_map().dump();
  // Python's json keeps the last of repeated keys.
  text.replace(text.find("\"lane_type\":\"VEHICLE\""), 21,
               "\"lane_type\":\"VEHICLE\",\"lane_type\":\"BUS\"");
  auto map = StaticMap::parse(text, kName);
  ASSERT_TRUE(map.has_value()) << map.error();
  EXPECT_EQ(map->lane_segments()[0].lane_type, LaneType::kBus);
  Json j = small_map();
  j["lane_segments"]["101"]["speed_limit_mps"] = 13.9;
  j["lane_segments"]["101"]["left_lane_boundary"][0]["w"] = "ignored";
  j["extra_top_level"] = Json::array();
  auto map2 = parse_json(j);
  ASSERT_TRUE(map2.has_value()) << map2.error();
}

TEST(StaticMapParse, HostileKeysStayOnOneLine) {
  Json j = small_map();
  Json lane = j["lane_segments"]["101"];
  lane["lane_type"] = "X\n";
  j["lane_segments"].erase("101");
  j["lane_segments"][std::string("a\nb'c") + std::string(100, 'k')] = lane;
  auto map = parse_json(j);
  ASSERT_FALSE(map.has_value());
  EXPECT_EQ(map.error().find('\n'), std::string::npos);
  EXPECT_NE(map.error().find("['a\\x0ab\\x27c"), std::string::npos) << map.error();
  EXPECT_NE(map.error().find("...'].lane_type: unknown lane type 'X\\x0a'"), std::string::npos)
      << map.error();
}

TEST(StaticMapParse, FromElementsValidates) {
  auto good = parse_json(small_map());
  ASSERT_TRUE(good.has_value());
  std::vector<LaneSegment> lanes = good->lane_segments();
  lanes[1].right_boundary_W.clear();
  auto empty = StaticMap::from_elements({}, lanes, {}, "gen");
  ASSERT_FALSE(empty.has_value());
  EXPECT_EQ(empty.error(),
            "gen: lane_segments['102'].right_lane_boundary: expected at least one point, got none");
  lanes = good->lane_segments();
  lanes[0].left_boundary_W[1].y = std::nan("");
  auto nan = StaticMap::from_elements({}, lanes, {}, "gen");
  ASSERT_FALSE(nan.has_value());
  EXPECT_EQ(nan.error(),
            "gen: lane_segments['101'].left_lane_boundary[1].y: expected a finite number of "
            "magnitude <= 1e9 m");
  lanes = good->lane_segments();
  lanes[1].id = 101;
  EXPECT_FALSE(StaticMap::from_elements({}, lanes, {}, "gen").has_value());
  auto ok = StaticMap::from_elements(good->drivable_areas(), good->lane_segments(),
                                     good->pedestrian_crossings(), "gen");
  ASSERT_TRUE(ok.has_value()) << ok.error();
  EXPECT_TRUE(*ok == *good);
  EXPECT_EQ(ok->lane_index(102), std::optional<size_t>(1));
}

TEST(StaticMapParse, LargeDocumentsAndThreads) {
  // Above 1 MiB the parser is a fresh one (the per-thread one stays small); results agree.
  Json j = small_map();
  Json& boundary = j["drivable_areas"]["5"]["area_boundary"];
  for (int i = 0; i < 40000; ++i) boundary.push_back(point_json(i * 0.25, -i * 0.5, 1.0 / (i + 1)));
  const std::string big = j.dump();
  ASSERT_GT(big.size(), size_t{1} << 20);
  auto map = StaticMap::parse(big, kName);
  ASSERT_TRUE(map.has_value()) << map.error();
  ASSERT_EQ(map->drivable_areas()[0].boundary_W.size(), 40003u);
  EXPECT_EQ(map->drivable_areas()[0].boundary_W[40002],
            (Point3{39999 * 0.25, -39999 * 0.5, 1.0 / 40000}));
  auto again = StaticMap::parse(static_map_to_json(*map), kName);
  ASSERT_TRUE(again.has_value()) << again.error();
  EXPECT_TRUE(*again == *map);
  // Concurrent parses use one parser per thread.
  const std::string small = small_map().dump();
  const auto expected = StaticMap::parse(small, kName);
  ASSERT_TRUE(expected.has_value());
  std::vector<std::thread> threads;
  std::vector<int> mismatches(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 200; ++i) {
        auto m = StaticMap::parse(i % 2 ? small : big.substr(0, 1000), kName);
        if (i % 2 && !(m.has_value() && *m == *expected)) ++mismatches[t];
        if (!(i % 2) && m.has_value()) ++mismatches[t];
      }
    });
  }
  for (auto& thread : threads) thread.join();
  EXPECT_EQ(mismatches, std::vector<int>(4, 0));
}

TEST(StaticMapLoad, FileErrorsNameTheFile) {
  const fs::path dir = testing::make_temp_dir("jp-static-map-load");
  auto missing = StaticMap::load(dir / "nope.json");
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().find("nope.json"), std::string::npos);
  auto directory = StaticMap::load(dir);
  ASSERT_FALSE(directory.has_value());
  EXPECT_NE(directory.error().find(dir.string()), std::string::npos);
  const fs::path empty = dir / "empty.json";
  std::ofstream(empty).close();
  auto empty_map = StaticMap::load(empty);
  ASSERT_FALSE(empty_map.has_value());
  EXPECT_EQ(empty_map.error().rfind(empty.string() + ": invalid JSON: ", 0), 0u)
      << empty_map.error();
  const fs::path good = dir / "good.json";
  ASSERT_TRUE(write_file_atomic(good, small_map().dump()).is_ok());
  auto loaded = StaticMap::load(good);
  ASSERT_TRUE(loaded.has_value()) << loaded.error();
  EXPECT_EQ(loaded->lane_segments().size(), 2u);
}

}  // namespace
}  // namespace jp::av2
