// Argoverse 2 enums and constants (av2-spec.md §1.3, §1.4, §3.2).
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

// Physical bounds of the values in AV2 files, checked when a scenario, a map or a forecast is
// read: a value past them is a corrupt file (one flipped exponent bit turns 4312.5 m into
// 1e80 m), never a position, so the file is rejected with the row and the cause. The same
// rules hold for the ground truth that `eval` reads.
// |x|, |y|: AV2 city frames span a few km; the bound keeps every squared distance finite.
inline constexpr double kMaxAbsCoordinate_m = 1e9;
// One scenario is 11 s of one place (a radius of ~150 m around the focal track): every position
// lies within this distance of the focal track's current (or first) position.
inline constexpr double kMaxScenarioExtent_m = 1e5;
// |(vx, vy)|: nothing on a road moves faster than sound.
inline constexpr double kMaxSpeed_mps = 343.0;
// |heading|: AV2 writes headings in [-pi, pi]; any angle in [-2 pi, 2 pi] is accepted.
inline constexpr double kMaxAbsHeading_rad = 6.283185307179586 + 1e-6;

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
