// Options of the SIMPL scene preprocessing (simpl-spec.md §1). The defaults reproduce the
// public reference code exactly, quirks included (§8); each quirk fix is an opt-in flag here.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "jp/core/status.h"
#include "jp/scene/feature_layout.h"

namespace jp::scene {

// Which time axis a scenario gets (the reference decides by its `--mode`).
enum class FutureMode : uint8_t {
  kAuto,        // with future iff any track has a state after the last observed step
  kWithFuture,  // train/val: T = obs + pred steps
  kNoFuture,    // test: T = obs steps, future arrays have length 0 (states after are ignored)
};

// What to do with a lane piece whose end points coincide (p10 == p0), where the reference
// divides by zero and stores NaN directions (quirk 8B.10).
enum class DegenerateLanePolicy : uint8_t {
  // Documented fallback: the direction of the first non-zero step between consecutive samples of
  // the piece, or the scene +x axis when the piece has zero length. Counted in
  // SimplScene::num_degenerate_lane_tokens and logged.
  kFallback,
  kError,  // the scene fails with an error naming the lane segment
};

struct SceneOptions {
  double far_from_map_dist_m =
      20.0;  // FAR_DIST_THRES: unscored/fragment tracks farther are dropped
  double lane_segment_length_m = 15.0;  // SEG_LENGTH: pieces are max(floor(len / 15), 1) per lane
  int lane_nodes = kDefaultLaneNodes;   // SEG_N_NODE: nodes per lane token (nodes + 1 samples)
  int obs_steps = kDefaultObsSteps;     // obs_len; the actor input keeps steps 2..obs-1
  int pred_steps = kDefaultPredSteps;   // pred_len
  FutureMode future_mode = FutureMode::kAuto;  // train/val vs test time axis
  // Fix for quirk 8B.2: the far-from-map test uses the states at timesteps < obs_steps instead of
  // the first obs_steps recorded states (which include future states of late-starting tracks).
  bool far_filter_observed_steps_only = false;
  DegenerateLanePolicy degenerate_lane_policy = DegenerateLanePolicy::kFallback;

  // Names the first bad field, e.g. "scene options: obs_steps = 2 (must be >= 3)".
  Status validate() const;
  // Stable 64-bit FNV-1a hash of every field that changes the output (cache key).
  uint64_t hash() const;
  // One line "far_from_map_dist_m=20 lane_segment_length_m=15 ..." (logs, cache manifests).
  std::string to_string() const;
};

std::string_view to_string(FutureMode mode);
std::string_view to_string(DegenerateLanePolicy policy);

}  // namespace jp::scene
