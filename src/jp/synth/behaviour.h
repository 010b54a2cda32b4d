// Driver and road-user behaviour models: per-agent parameters, IDM car following
// (Treiber, Hennecke & Helbing 2000), kinematic helpers for gap acceptance, and the
// minimum-jerk lateral profile of a lane change.
#pragma once

#include "jp/synth/rng.h"
#include "jp/synth/road_layout.h"

namespace jp::synth {

struct DriverParams {
  double speed_factor = 1.0;          // desired speed / speed limit
  double desired_speed = 0.0;         // absolute cap (cyclists, pedestrians), m/s; 0: none
  double time_headway = 1.4;          // IDM T, s
  double min_gap = 2.0;               // IDM s0, m
  double max_accel = 1.5;             // IDM a, m/s^2
  double comfort_decel = 2.5;         // IDM b, m/s^2
  double lateral_accel = 2.3;         // curve speed is sqrt(a_lat / kappa), m/s^2
  double gap_margin = 1.5;            // time a yielding driver wants beyond clearing a conflict, s
  double merge_gap = 1.0;             // time gap accepted when merging, s
  double politeness = 0.3;            // MOBIL politeness p
  double lane_change_threshold = 0.2; // MOBIL switching threshold, m/s^2
  double stop_duration = 0.8;         // standing time at a stop sign, s
  double lane_change_time = 4.0;      // duration of a lane change at the current speed, s
};

// Hard limits of the simulation (the tests assert a little above them).
inline constexpr double kMaxBrake = 6.5;        // emergency deceleration, m/s^2
inline constexpr double kSimStepS = 0.1;        // 10 Hz, as AV2

DriverParams sample_driver(AgentClass agent_class, Rng& rng);

// IDM acceleration without a leader toward desired speed v0.
double idm_free(const DriverParams& p, double v, double v0);
// IDM acceleration behind a leader `gap` metres ahead (bumper to bumper) moving at v_lead.
double idm_follow(const DriverParams& p, double v, double v0, double gap, double v_lead);
// Time to travel `distance` from speed v with constant acceleration (speed capped at v_max).
double time_to_cover(double distance, double v, double accel, double v_max);

// Minimum-jerk lane change: remaining fraction of the lateral offset at progress tau in [0, 1]
// (1 -> 0), and its derivative with respect to tau.
double lane_change_fraction(double tau);
double lane_change_fraction_slope(double tau);

}  // namespace jp::synth
