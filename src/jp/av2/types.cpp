#include "jp/av2/types.h"

namespace jp::av2 {

namespace {
constexpr std::array<std::string_view, kNumObjectTypes> kObjectTypeNames = {
    "vehicle", "pedestrian",   "motorcyclist", "cyclist",           "bus",
    "static",  "background",   "construction", "riderless_bicycle", "unknown"};
constexpr std::array<std::string_view, 3> kLaneTypeNames = {"VEHICLE", "BIKE", "BUS"};
constexpr std::array<std::string_view, 15> kLaneMarkTypeNames = {
    "DASH_SOLID_YELLOW",   "DASH_SOLID_WHITE",   "DASHED_WHITE",      "DASHED_YELLOW",
    "DOUBLE_SOLID_YELLOW", "DOUBLE_SOLID_WHITE", "DOUBLE_DASH_YELLOW", "DOUBLE_DASH_WHITE",
    "SOLID_YELLOW",        "SOLID_WHITE",        "SOLID_DASH_WHITE",  "SOLID_DASH_YELLOW",
    "SOLID_BLUE",          "NONE",               "UNKNOWN"};

template <typename Enum, size_t N>
std::optional<Enum> parse_name(const std::array<std::string_view, N>& names,
                               std::string_view text) {
  for (size_t i = 0; i < N; ++i) {
    if (names[i] == text) return static_cast<Enum>(i);
  }
  return std::nullopt;
}
}  // namespace

std::string_view to_string(ObjectType type) { return kObjectTypeNames[static_cast<int>(type)]; }
std::optional<ObjectType> parse_object_type(std::string_view text) {
  return parse_name<ObjectType>(kObjectTypeNames, text);
}
std::string_view to_string(LaneType type) { return kLaneTypeNames[static_cast<int>(type)]; }
std::optional<LaneType> parse_lane_type(std::string_view text) {
  return parse_name<LaneType>(kLaneTypeNames, text);
}
std::string_view to_string(LaneMarkType type) {
  return kLaneMarkTypeNames[static_cast<int>(type)];
}
std::optional<LaneMarkType> parse_lane_mark_type(std::string_view text) {
  return parse_name<LaneMarkType>(kLaneMarkTypeNames, text);
}

bool is_static_type(ObjectType type) {
  return type == ObjectType::kStatic || type == ObjectType::kBackground ||
         type == ObjectType::kConstruction || type == ObjectType::kRiderlessBicycle;
}

}  // namespace jp::av2
