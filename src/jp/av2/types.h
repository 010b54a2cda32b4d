// Argoverse 2 enums and constants (av2-format.md §1.3, §1.4, §3.2).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace jp::av2 {

inline constexpr int kNumTimesteps = 110;   // 11 s at 10 Hz
inline constexpr int kNumObservedSteps = 50;  // timesteps 0..49; 49 is "now"
inline constexpr int kNumFutureSteps = 60;    // timesteps 50..109
inline constexpr int kCurrentStep = kNumObservedSteps - 1;
inline constexpr double kStepHz = 10.0;

enum class ObjectType : uint8_t {
  kVehicle,
  kPedestrian,
  kMotorcyclist,
  kCyclist,
  kBus,
  kStatic,
  kBackground,
  kConstruction,
  kRiderlessBicycle,
  kUnknown,
};
inline constexpr int kNumObjectTypes = 10;

enum class TrackCategory : uint8_t {
  kTrackFragment = 0,
  kUnscoredTrack = 1,
  kScoredTrack = 2,
  kFocalTrack = 3,
};
inline constexpr int kNumTrackCategories = 4;

enum class LaneType : uint8_t { kVehicle, kBike, kBus };

enum class LaneMarkType : uint8_t {
  kDashSolidYellow,
  kDashSolidWhite,
  kDashedWhite,
  kDashedYellow,
  kDoubleSolidYellow,
  kDoubleSolidWhite,
  kDoubleDashYellow,
  kDoubleDashWhite,
  kSolidYellow,
  kSolidWhite,
  kSolidDashWhite,
  kSolidDashYellow,
  kSolidBlue,
  kNone,
  kUnknown,
};

// AV2 string <-> enum (the exact strings of the files: lowercase object types, uppercase lanes).
std::string_view to_string(ObjectType type);
std::optional<ObjectType> parse_object_type(std::string_view text);
std::string_view to_string(LaneType type);
std::optional<LaneType> parse_lane_type(std::string_view text);
std::string_view to_string(LaneMarkType type);
std::optional<LaneMarkType> parse_lane_mark_type(std::string_view text);

// Static object types per the av2 visualiser (display semantics only).
bool is_static_type(ObjectType type);

}  // namespace jp::av2
