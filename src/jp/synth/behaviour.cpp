#include "jp/synth/behaviour.h"

#include <algorithm>
#include <cmath>

namespace jp::synth {

DriverParams sample_driver(AgentClass agent_class, Rng& rng) {
  DriverParams p;
  switch (agent_class) {
    case AgentClass::kBus:
      p.speed_factor = rng.uniform(0.8, 0.95);
      p.time_headway = rng.uniform(1.5, 2.2);
      p.min_gap = rng.uniform(2.5, 3.5);
      p.max_accel = rng.uniform(0.8, 1.2);
      p.comfort_decel = rng.uniform(1.5, 2.2);
      p.lateral_accel = rng.uniform(1.5, 2.0);
      p.gap_margin = rng.uniform(1.5, 3.0);
      p.merge_gap = rng.uniform(1.2, 2.0);
      p.politeness = rng.uniform(0.3, 0.8);
      p.lane_change_threshold = rng.uniform(0.4, 0.8);
      p.stop_duration = rng.uniform(0.8, 1.8);
      p.lane_change_time = rng.uniform(5.0, 6.5);
      break;
    case AgentClass::kBike:
      p.speed_factor = 1.0;
      p.desired_speed = rng.uniform(3.5, 7.0);
      p.time_headway = rng.uniform(1.0, 1.6);
      p.min_gap = rng.uniform(1.0, 2.0);
      p.max_accel = rng.uniform(0.8, 1.4);
      p.comfort_decel = rng.uniform(1.5, 2.5);
      p.lateral_accel = rng.uniform(1.5, 2.5);
      p.gap_margin = rng.uniform(1.0, 2.5);
      p.merge_gap = rng.uniform(1.0, 2.0);
      p.stop_duration = rng.uniform(0.3, 1.0);
      break;
    default:
      p.speed_factor = rng.clamped_normal(0.98, 0.06, 0.85, 1.08);
      p.time_headway = rng.uniform(1.0, 1.8);
      p.min_gap = rng.uniform(1.5, 3.0);
      p.max_accel = rng.uniform(1.2, 2.4);
      p.comfort_decel = rng.uniform(1.8, 3.0);
      p.lateral_accel = rng.uniform(1.8, 2.8);
      p.gap_margin = rng.uniform(0.5, 2.5);
      p.merge_gap = rng.uniform(0.6, 1.6);
      p.politeness = rng.uniform(0.0, 0.6);
      p.lane_change_threshold = rng.uniform(0.1, 0.4);
      p.stop_duration = rng.uniform(0.4, 1.5);
      p.lane_change_time = rng.uniform(3.5, 5.5);
      break;
  }
  return p;
}

double idm_free(const DriverParams& p, double v, double v0) {
  if (v0 <= 0.01) return -p.comfort_decel * std::min(1.0, v / 1.0);
  const double ratio = v / v0;
  const double r2 = ratio * ratio;
  double a = p.max_accel * (1.0 - r2 * r2);
  // Above the desired speed IDM can ask for more than a comfortable deceleration; cap it.
  return std::max(a, -p.comfort_decel);
}

double idm_follow(const DriverParams& p, double v, double v0, double gap, double v_lead) {
  const double free = idm_free(p, v, v0);
  if (gap <= 0.05) return -kMaxBrake;
  const double dv = v - v_lead;
  const double s_star =
      p.min_gap + std::max(0.0, v * p.time_headway + v * dv / (2.0 * std::sqrt(p.max_accel * p.comfort_decel)));
  const double ratio = s_star / gap;
  return std::min(free, p.max_accel * (1.0 - ratio * ratio)) ;
}

double time_to_cover(double distance, double v, double accel, double v_max) {
  if (distance <= 0.0) return 0.0;
  v = std::max(0.0, v);
  if (accel <= 1e-6) return v > 1e-3 ? distance / v : 1e9;
  const double t_to_max = std::max(0.0, (v_max - v) / accel);
  const double d_to_max = v * t_to_max + 0.5 * accel * t_to_max * t_to_max;
  if (distance <= d_to_max) return (-v + std::sqrt(v * v + 2.0 * accel * distance)) / accel;
  return t_to_max + (distance - d_to_max) / std::max(v_max, 0.1);
}

double lane_change_fraction(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t3 = tau * tau * tau;
  return 1.0 - t3 * (10.0 - 15.0 * tau + 6.0 * tau * tau);
}

double lane_change_fraction_slope(double tau) {
  if (tau <= 0.0 || tau >= 1.0) return 0.0;
  const double t2 = tau * tau;
  return -30.0 * t2 * (1.0 - tau) * (1.0 - tau);
}

}  // namespace jp::synth
