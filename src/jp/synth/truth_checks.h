// Physical plausibility of simulated ground truth: footprints never overlap, accelerations,
// yaw rates and speeds stay within limits, vehicles stay on the drivable area. The generator
// resimulates a scenario that fails these checks.
#pragma once

#include <string>
#include <vector>

#include "jp/synth/geometry.h"
#include "jp/synth/traffic_sim.h"

namespace jp::synth {

struct PlausibilityLimits {
  double max_accel_mps2 = 8.0;        // |dv/dt| from consecutive velocities
  double max_yaw_rate_rps = 1.5;      // vehicles and cyclists, rad/s
  double speed_margin = 1.12;         // speeds up to margin * the layout's highest limit ...
  double speed_slack_mps = 0.5;       // ... plus this
  double footprint_shrink_m = 0.0;    // boxes shrunk by this on every side before the test
};

struct PlausibilityReport {
  int overlaps = 0;
  int accel_violations = 0;
  int yaw_violations = 0;
  int speed_violations = 0;
  int offroad = 0;
  std::string first_problem;  // human-readable description of the first violation

  bool ok() const {
    return overlaps == 0 && accel_violations == 0 && yaw_violations == 0 &&
           speed_violations == 0 && offroad == 0;
  }
};

// The footprint of an agent in a state (pedestrians: a disc of radius 0.3 m).
Footprint agent_footprint(const AgentRecord& agent, const TruthState& state, double shrink_m);

// `agents` and `drivable_areas` must be in the same frame.
PlausibilityReport check_plausibility(const std::vector<AgentRecord>& agents,
                                      const std::vector<std::vector<Vec2>>& drivable_areas,
                                      double max_speed_limit_mps, const PlausibilityLimits& limits);

}  // namespace jp::synth
