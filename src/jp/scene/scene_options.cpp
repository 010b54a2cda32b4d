#include "jp/scene/scene_options.h"

#include <cmath>
#include <cstdio>

#include "jp/av2/types.h"

namespace jp::scene {

namespace {

std::string format_double(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.17g", value);
  return buffer;
}

}  // namespace

std::string_view to_string(FutureMode mode) {
  switch (mode) {
    case FutureMode::kAuto:
      return "auto";
    case FutureMode::kWithFuture:
      return "with_future";
    case FutureMode::kNoFuture:
      return "no_future";
  }
  return "?";
}

std::string_view to_string(DegenerateLanePolicy policy) {
  switch (policy) {
    case DegenerateLanePolicy::kFallback:
      return "fallback";
    case DegenerateLanePolicy::kError:
      return "error";
  }
  return "?";
}

Status SceneOptions::validate() const {
  const auto bad = [](const std::string& field, const std::string& value, const char* rule) {
    return Status::error("scene options: " + field + " = " + value + " (" + rule + ")");
  };
  if (!(std::isfinite(far_from_map_dist_m) && far_from_map_dist_m >= 0.0)) {
    return bad("far_from_map_dist_m", format_double(far_from_map_dist_m), "must be finite, >= 0");
  }
  if (!(std::isfinite(lane_segment_length_m) && lane_segment_length_m > 0.0)) {
    return bad("lane_segment_length_m", format_double(lane_segment_length_m),
               "must be finite, > 0");
  }
  if (lane_nodes < 1 || lane_nodes > 1000) {
    return bad("lane_nodes", std::to_string(lane_nodes), "must be in 1..1000");
  }
  if (obs_steps < kActorFirstStep + 1 || obs_steps > av2::kNumTimesteps) {
    return bad("obs_steps", std::to_string(obs_steps), "must be in 3..110");
  }
  if (pred_steps < 0 || obs_steps + pred_steps > av2::kNumTimesteps) {
    return bad("pred_steps", std::to_string(pred_steps), "must be >= 0 with obs + pred <= 110");
  }
  return Status::ok();
}

std::string SceneOptions::to_string() const {
  return "far_from_map_dist_m=" + format_double(far_from_map_dist_m) +
         " lane_segment_length_m=" + format_double(lane_segment_length_m) +
         " lane_nodes=" + std::to_string(lane_nodes) + " obs_steps=" + std::to_string(obs_steps) +
         " pred_steps=" + std::to_string(pred_steps) +
         " future_mode=" + std::string(scene::to_string(future_mode)) +
         " far_filter_observed_steps_only=" + (far_filter_observed_steps_only ? "1" : "0") +
         " degenerate_lane_policy=" + std::string(scene::to_string(degenerate_lane_policy));
}

uint64_t SceneOptions::hash() const {
  // FNV-1a over the canonical text form: stable across builds and platforms.
  uint64_t h = 14695981039346656037ull;
  for (const char c : to_string()) {
    h ^= static_cast<uint8_t>(c);
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace jp::scene
