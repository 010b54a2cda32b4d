// Private state of TrafficSimulator, shared by traffic_sim.cpp, traffic_spawn.cpp and
// pedestrian_sim.cpp. Not part of the public interface.
#pragma once

#include <array>
#include <climits>
#include <vector>

#include "jp/synth/traffic_sim.h"

namespace jp::synth {

struct TrafficSimulator::Agent {
  int index = 0;
  AgentClass agent_class = AgentClass::kCar;
  av2::ObjectType object_type = av2::ObjectType::kVehicle;
  double length = 4.5;   // m
  double width = 1.9;    // m
  DriverParams params;
  bool active = false;
  bool is_static = false;     // parked cars, blockers, objects, standing pedestrians
  bool lane_bound = false;    // follows lanes (vehicles, cyclists, blockers)
  bool is_pedestrian = false;
  int record = -1;            // index into records_

  // Lane following: the route is a successor chain; S is the centre position along it.
  std::array<int, kMaxRoute> route{};
  std::array<double, kMaxRoute> route_start{};  // route coordinate of each lane's start, m
  int route_len = 0;
  int route_pos = 0;          // lane the centre is on
  double S = 0.0;             // m
  double v = 0.0;             // m/s along the route
  double a = 0.0;             // m/s^2 last applied
  int dest_group = -1;
  int movement_rank = 0;      // rank of the junction movement on the route
  bool in_box = false;        // past its stop line / inside the junction
  int fallback_from = -1;     // route index from which the route no longer reaches dest_group
                              // (a lane change is still needed); -1 when it does

  // Lane change in progress (lateral offset relative to the current lane, left positive).
  bool lc_active = false;
  int lc_side = 0;            // +1 moved left, -1 moved right
  double lc_S0 = 0.0;
  double lc_len = 1.0;
  double lc_d0 = 0.0;
  int lc_cooldown = 0;        // steps before the next lane change may start
  double lateral = 0.0;
  double lateral_slope = 0.0; // d lateral / d S

  // Stop control.
  int stop_done_lane = -1;    // lane whose stop line this agent has stopped at
  double stop_timer = 0.0;
  int stop_arrival_step = INT_MAX;
  double wait_s = 0.0;        // time spent waiting for right of way (impatience)

  // Per-step cache (refreshed before the accelerations are computed).
  double stop_S = 0.0;        // required stop position ahead (route coordinate), +inf if none
  int stop_k = -1;            // route index of the lane holding it
  double stop_hold_s = 0.0;   // extra time before it may pass that stop line
  double cruise_speed = 3.0;  // speed used to estimate arrival times, m/s

  // Pedestrians: a private copy of the path, offset to keep right.
  std::vector<Vec2> ped_points;
  std::vector<double> ped_cum;
  std::vector<double> ped_speed_cap;  // per path point: sqrt(a_lat * turn radius), m/s
  double ped_s = 0.0;
  double ped_v_des = 1.3;
  int crosswalk = -1;
  double cross_s0 = 0.0;      // path arc length where the crossing starts / ends
  double cross_s1 = 0.0;
  int ped_state = 0;          // 0 approaching, 1 waiting at the curb, 2 crossing, 3 leaving
  double ped_u_dir = 1.0;     // +1 when walking along the crosswalk axis

  // Pose (layout frame).
  Vec2 p;
  double heading = 0.0;
  Vec2 vel;

  // Interaction bookkeeping.
  int yield_partner = -1;
  InteractionKind yield_kind = InteractionKind::kYield;
  int yield_begin = 0;
  std::array<int, 6> open_passes{};
  int num_open_passes = 0;

  double front() const { return S + 0.5 * length; }
  double rear() const { return S - 0.5 * length; }
};

struct TrafficSimulator::Registration {
  int agent = -1;
  int route_index = -1;  // index into the agent's route; -1 for a lane-change ghost
  double s = 0.0;        // agent centre in this lane's arc length, m
};

struct TrafficSimulator::Constraint {
  double accel = 1e9;
  int partner = -1;
  InteractionKind kind = InteractionKind::kYield;
  bool is_yield = false;

  void take(double a, int who, bool yield, InteractionKind what) {
    if (a < accel) {
      accel = a;
      partner = who;
      is_yield = yield;
      kind = what;
    }
  }
};

struct TrafficSimulator::ZonePass {
  int zone = -1;
  int agent = -1;
  int side = 0;
  int enter_step = 0;
  int exit_step = INT_MAX;
};

}  // namespace jp::synth
