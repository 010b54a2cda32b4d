#include "jp/synth/truth_checks.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace jp::synth {

namespace {

using av2::ObjectType;

bool is_vehicle(ObjectType type) { return type == ObjectType::kVehicle || type == ObjectType::kBus; }

std::string describe(const char* what, int step, size_t a, size_t b, double value) {
  char buffer[160];
  std::snprintf(buffer, sizeof(buffer), "%s at timestep %d (agents %zu, %zu, value %.3f)", what,
                step, a, b, value);
  return buffer;
}

}  // namespace

Footprint agent_footprint(const AgentRecord& agent, const TruthState& state, double shrink_m) {
  Footprint f;
  f.center = {state.x, state.y};
  f.heading = state.heading;
  if (agent.object_type == ObjectType::kPedestrian) {
    f.is_disc = true;
    f.half_width = std::max(0.05, 0.3 - shrink_m);
    f.half_length = f.half_width;
  } else {
    f.half_length = std::max(0.05, 0.5 * agent.length - shrink_m);
    f.half_width = std::max(0.05, 0.5 * agent.width - shrink_m);
  }
  return f;
}

PlausibilityReport check_plausibility(const std::vector<AgentRecord>& agents,
                                      const std::vector<std::vector<Vec2>>& drivable_areas,
                                      double max_speed_limit_mps, const PlausibilityLimits& limits) {
  PlausibilityReport report;
  auto note = [&](std::string text) {
    if (report.first_problem.empty()) report.first_problem = std::move(text);
  };
  const size_t n = agents.size();
  constexpr double kDt = 1.0 / av2::kStepHz;
  const double max_speed = limits.speed_margin * max_speed_limit_mps + limits.speed_slack_mps;

  // Per-agent kinematics and the drivable area.
  for (size_t i = 0; i < n; ++i) {
    const AgentRecord& agent = agents[i];
    const bool vehicle = is_vehicle(agent.object_type);
    const bool turning = vehicle || agent.object_type == ObjectType::kCyclist ||
                         agent.object_type == ObjectType::kMotorcyclist;
    for (int t = 0; t < av2::kNumTimesteps; ++t) {
      const TruthState& s = agent.states[static_cast<size_t>(t)];
      if (!s.present) continue;
      const double speed = std::hypot(s.vx, s.vy);
      if (speed > max_speed) {
        ++report.speed_violations;
        note(describe("speed", t, i, i, speed));
      }
      if (vehicle && (!agent.is_static || t == 0 || !agent.states[static_cast<size_t>(t - 1)].present)) {
        bool inside = false;
        for (const auto& ring : drivable_areas) {
          if (point_in_polygon({s.x, s.y}, ring)) {
            inside = true;
            break;
          }
        }
        if (!inside) {
          ++report.offroad;
          note(describe("off the drivable area", t, i, i, 0.0));
        }
      }
      if (t == 0) continue;
      const TruthState& prev = agent.states[static_cast<size_t>(t - 1)];
      if (!prev.present) continue;
      const double accel = std::hypot(s.vx - prev.vx, s.vy - prev.vy) / kDt;
      if (accel > limits.max_accel_mps2) {
        ++report.accel_violations;
        note(describe("acceleration", t, i, i, accel));
      }
      if (turning) {
        const double yaw_rate = std::abs(angle_diff(s.heading, prev.heading)) / kDt;
        if (yaw_rate > limits.max_yaw_rate_rps) {
          ++report.yaw_violations;
          note(describe("yaw rate", t, i, i, yaw_rate));
        }
      }
    }
  }

  // Overlaps: sweep along x per timestep with bounding radii.
  struct Item {
    double x_min;
    double x_max;
    size_t agent;
    Footprint f;
    double radius;
  };
  std::vector<Item> items;
  items.reserve(n);
  for (int t = 0; t < av2::kNumTimesteps; ++t) {
    items.clear();
    for (size_t i = 0; i < n; ++i) {
      const TruthState& s = agents[i].states[static_cast<size_t>(t)];
      if (!s.present) continue;
      const Footprint f = agent_footprint(agents[i], s, limits.footprint_shrink_m);
      const double r = f.is_disc ? f.half_width : std::hypot(f.half_length, f.half_width);
      items.push_back({f.center.x - r, f.center.x + r, i, f, r});
    }
    std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.x_min < b.x_min; });
    for (size_t a = 0; a < items.size(); ++a) {
      for (size_t b = a + 1; b < items.size() && items[b].x_min < items[a].x_max; ++b) {
        if (std::abs(items[a].f.center.y - items[b].f.center.y) > items[a].radius + items[b].radius) continue;
        if (footprints_overlap(items[a].f, items[b].f)) {
          ++report.overlaps;
          note(describe("footprint overlap", t, items[a].agent, items[b].agent, 0.0));
        }
      }
    }
  }
  return report;
}

}  // namespace jp::synth
