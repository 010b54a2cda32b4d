// Interaction mode of the traffic simulator (traffic_sim.h, InteractionPlan): the pair of cars
// is placed, not searched for. Before the warm-up a crossing zone is chosen whose two lanes are
// reached from two entry lanes by lane following alone, without a stop sign, a blocker or a
// light that is not green on the way; the two approaches are kept free of other traffic ahead of
// the pair; each member's free drive (no leader, speed limits, curves) is predicted step by step
// with the simulator's own integration, which gives the timestep at which it must enter (at the
// start of its entry lane, or further along at the start of the warm-up) to reach the zone at its
// planned timestep. From the decide step on, the yielding member slows down to enter the zone
// shortly after the other has cleared it (soft_yield).
#include <algorithm>
#include <cmath>
#include <limits>

#include "jp/synth/traffic_sim.h"
#include "jp/synth/traffic_sim_internal.h"

namespace jp::synth {

namespace {

constexpr double kDt = kSimStepS;
constexpr double kInf = std::numeric_limits<double>::infinity();

// As the simulator's desired speed (traffic_sim.cpp).
double free_speed(const DriverParams& p, const SimLane& lane) {
  double limit = lane.speed_limit * p.speed_factor;
  if (p.desired_speed > 0.0) limit = std::min(limit, p.desired_speed);
  if (lane.max_curvature > 1e-4) limit = std::min(limit, std::sqrt(p.lateral_accel / lane.max_curvature));
  return limit;
}

}  // namespace

void TrafficSimulator::free_drive_step(Agent& agent) {
  // The terms of vehicle_acceleration() that apply to a driver alone on its lanes.
  const DriverParams& p = agent.params;
  const SimLane& lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(agent.route_pos)])];
  double a = idm_free(p, agent.v, free_speed(p, lane));
  const double look = agent.v * agent.v / (2.0 * 1.0) + 20.0;
  for (int j = agent.route_pos + 1; j < agent.route_len; ++j) {
    const double d = agent.route_start[static_cast<size_t>(j)] - agent.S;
    if (d > look) break;
    const double vj = free_speed(p, layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(j)])]);
    if (agent.v > vj) a = std::min(a, (vj * vj - agent.v * agent.v) / (2.0 * std::max(d, 1.0)) - 0.1);
  }
  integrate_vehicle(agent, std::clamp(a, -kMaxBrake, p.max_accel));
}

bool TrafficSimulator::predict_free_drive(Agent agent, double entry, int max_steps, std::vector<double>* S) {
  S->clear();
  S->push_back(agent.S);
  for (int k = 0; k < max_steps; ++k) {
    if (agent.front() >= entry) return true;
    free_drive_step(agent);
    if (!agent.active) return false;
    S->push_back(agent.S);
  }
  return agent.front() >= entry;
}

bool TrafficSimulator::plan_interaction_pair() {
  const InteractionPlan& plan = config_.interaction;
  const int n_lanes = static_cast<int>(layout_.lanes.size());
  pair_lane_.assign(static_cast<size_t>(n_lanes), 0);
  std::vector<uint8_t> blocked(static_cast<size_t>(n_lanes), 0);
  for (const LaneBlocker& blocker : layout_.blockers) blocked[static_cast<size_t>(blocker.lane)] = 1;

  std::vector<int> zones;
  for (int z = 0; z < static_cast<int>(layout_.zones.size()); ++z) {
    if (layout_.zones[static_cast<size_t>(z)].kind == ZoneKind::kCrossing) zones.push_back(z);
  }
  for (int i = static_cast<int>(zones.size()) - 1; i > 0; --i) {
    std::swap(zones[static_cast<size_t>(i)], zones[static_cast<size_t>(rng_.uniform_int(0, i))]);
  }
  // The timing: which lane's member arrives first, when, and the other how much later.
  const int t_first = rng_.uniform_int(plan.arrive_min_step, plan.arrive_max_step);
  const int t_gap = rng_.uniform_int(0, plan.max_arrival_gap_steps);
  const int early_side = rng_.bernoulli(0.5) ? 0 : 1;
  std::array<DriverParams, 2> params;
  std::array<double, 2> length{};
  std::array<double, 2> width{};
  for (int m = 0; m < 2; ++m) {
    params[static_cast<size_t>(m)] = sample_driver(AgentClass::kCar, rng_);
    params[static_cast<size_t>(m)].desired_speed = rng_.uniform(plan.min_speed, plan.max_speed);
    length[static_cast<size_t>(m)] = rng_.uniform(4.2, 5.0);
    width[static_cast<size_t>(m)] = rng_.uniform(1.8, 1.98);
  }
  const int t_last_arrival = t_first + t_gap;

  // Lanes from an entry lane to `lane` by unique predecessors (vehicle lanes only).
  auto chain_to = [&](int lane, std::vector<int>* chain) {
    chain->clear();
    int cur = lane;
    while (true) {
      const SimLane& l = layout_.lanes[static_cast<size_t>(cur)];
      if (!class_may_use(AgentClass::kCar, l.lane_type) || l.stop_sign || blocked[static_cast<size_t>(cur)]) return false;
      chain->push_back(cur);
      if (static_cast<int>(chain->size()) > kMaxRoute / 2) return false;
      int pred = -1;
      for (int p : l.predecessors) {
        if (class_may_use(AgentClass::kCar, layout_.lanes[static_cast<size_t>(p)].lane_type)) {
          if (pred >= 0) return false;  // fed by two lanes: not a single approach
          pred = p;
        }
      }
      if (pred < 0) break;
      cur = pred;
    }
    std::reverse(chain->begin(), chain->end());
    return true;
  };

  constexpr int kMaxZoneTries = 24;
  int tries = 0;
  for (int z : zones) {
    if (++tries > kMaxZoneTries) break;
    const ConflictZone& zone = layout_.zones[static_cast<size_t>(z)];
    std::array<std::vector<int>, 2> chains;
    if (!chain_to(zone.lane[0], &chains[0]) || !chain_to(zone.lane[1], &chains[1])) continue;
    bool shared = false;
    for (int a : chains[0]) shared = shared || std::find(chains[1].begin(), chains[1].end(), a) != chains[1].end();
    if (shared) continue;
    // Arc lengths of the conflict point on the two lanes: the closest samples of the two centre
    // lines in the zone (crossing), the lanes' common end (merge).
    std::array<double, 2> point_s{};
    double cross_sin = 1.0;
    {
      const SimLane& a = layout_.lanes[static_cast<size_t>(zone.lane[0])];
      const SimLane& b = layout_.lanes[static_cast<size_t>(zone.lane[1])];
      if (zone.kind == ZoneKind::kMerge) {
        point_s = {a.length, b.length};
      } else {
        auto span = [](const SimLane& lane, double s0, double s1) {
          const int last = static_cast<int>(lane.center_L.size()) - 1;
          return std::pair{std::clamp(static_cast<int>(std::floor(s0 / lane.ds)), 0, last),
                           std::clamp(static_cast<int>(std::ceil(s1 / lane.ds)), 0, last)};
        };
        const auto [a0, a1] = span(a, zone.begin[0], zone.end[0]);
        const auto [b0, b1] = span(b, zone.begin[1], zone.end[1]);
        double best = kInf;
        for (int i = a0; i <= a1; ++i) {
          for (int j = b0; j <= b1; ++j) {
            const double d = squared_norm(a.center_L[static_cast<size_t>(i)] - b.center_L[static_cast<size_t>(j)]);
            if (d < best) {
              best = d;
              point_s = {i * a.ds, j * b.ds};
              cross_sin = std::abs(std::sin(a.heading_L[static_cast<size_t>(i)] - b.heading_L[static_cast<size_t>(j)]));
            }
          }
        }
      }
    }
    std::array<Agent, 2> prepared;
    std::array<int, 2> spawn_step{};
    bool ok = true;
    for (int side = 0; side < 2 && ok; ++side) {
      const std::vector<int>& chain = chains[static_cast<size_t>(side)];
      const int zone_lane = zone.lane[static_cast<size_t>(side)];
      int dest = -1;
      float best = std::numeric_limits<float>::infinity();
      for (int g = 0; g < static_cast<int>(layout_.exit_groups.size()); ++g) {
        const float cost = layout_.cost(AgentClass::kCar, g, zone_lane);
        if (cost < best) {
          best = cost;
          dest = g;
        }
      }
      if (dest < 0 || best >= RoadLayout::kLaneChangeCost) {
        ok = false;
        break;
      }
      Agent agent;
      agent.agent_class = AgentClass::kCar;
      agent.object_type = av2::ObjectType::kVehicle;
      agent.params = params[static_cast<size_t>(side)];
      agent.length = length[static_cast<size_t>(side)];
      agent.width = width[static_cast<size_t>(side)];
      agent.active = true;
      agent.lane_bound = true;
      agent.dest_group = dest;
      agent.S = 0.5 * agent.length + 0.2;
      build_route(agent, chain.front(), agent.S);
      // The route must follow the chain onto the zone's lane, without a lane change.
      int k_zone = -1;
      for (int k = 0; k < agent.route_len && k < static_cast<int>(chain.size()); ++k) {
        if (agent.route[static_cast<size_t>(k)] != chain[static_cast<size_t>(k)]) break;
        if (chain[static_cast<size_t>(k)] == zone_lane) k_zone = k;
      }
      if (k_zone < 0 || (agent.fallback_from >= 0 && agent.fallback_from <= k_zone + 1)) {
        ok = false;
        break;
      }
      // Timed on the pass (the centre 2 m before the conflict point: the middle of a crossing
      // zone, the common end of merging lanes).
      const double s_point = point_s[static_cast<size_t>(side)];
      const double entry = agent.route_start[static_cast<size_t>(k_zone)] + s_point - 2.0 + 0.5 * agent.length;
      const int target = side == early_side ? t_first : t_first + t_gap;
      std::vector<double> S;
      int spawn = 0;
      int skip = 0;  // free-drive steps already done when spawned (spawned further along)
      bool placed = false;
      for (int round = 0; round < 4 && !placed; ++round) {
        agent.v = free_speed(agent.params, layout_.lanes[static_cast<size_t>(chain.front())]);
        if (!predict_free_drive(agent, entry, target + warmup_steps_ + 400, &S)) break;
        const int K = static_cast<int>(S.size()) - 1;  // steps from the entry lane's start
        spawn = target - K;
        if (spawn < -warmup_steps_) {
          skip = -warmup_steps_ - spawn;
          spawn = -warmup_steps_;
          placed = true;
        } else if (spawn <= 0) {
          placed = true;
        } else {
          // The approach is too short for this speed: a slower driver.
          agent.params.desired_speed = std::max(4.0, agent.params.desired_speed * K / (target + 2.0));
        }
      }
      if (!placed) {
        ok = false;
        break;
      }
      // Lights on the way: green from a while before its stop line until well after both arrive.
      for (int k = 0; k <= k_zone && ok; ++k) {
        const SimLane& lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(k)])];
        if (lane.signal_group < 0 || lane.stop_s < 0.0) continue;
        const double stop_S = agent.route_start[static_cast<size_t>(k)] + lane.stop_s;
        int cross = static_cast<int>(S.size()) - 1;
        for (int j = 0; j < static_cast<int>(S.size()); ++j) {
          if (S[static_cast<size_t>(j)] + 0.5 * agent.length >= stop_S) {
            cross = j;
            break;
          }
        }
        const int from = spawn + (cross - skip) - 30;
        const int to = t_last_arrival + 30;
        for (int t = from; t <= to && ok; ++t) {
          ok = layout_.signal.light(lane.signal_group, (t + warmup_steps_) * kDt) == SignalPlan::Light::kGreen;
        }
      }
      if (!ok) break;
      // Advance the prepared agent to where it is when spawned.
      for (int k = 0; k < skip; ++k) free_drive_step(agent);
      prepared[static_cast<size_t>(side)] = agent;
      spawn_step[static_cast<size_t>(side)] = spawn;
    }
    if (!ok) continue;
    // Commit: the two members get agent indices now (inactive until their spawn step).
    pair_spawn_.clear();
    for (int side = 0; side < 2; ++side) {
      const int index = new_agent(AgentClass::kCar, av2::ObjectType::kVehicle);
      Agent& slot = agents_[static_cast<size_t>(index)];
      Agent agent = prepared[static_cast<size_t>(side)];
      agent.index = index;
      agent.record = slot.record;
      agent.active = true;
      slot = agent;
      slot.active = false;
      records_[static_cast<size_t>(slot.record)].length = agent.length;
      records_[static_cast<size_t>(slot.record)].width = agent.width;
      pair_spawn_.push_back(agent);
      pair_spawn_step_[static_cast<size_t>(side)] = spawn_step[static_cast<size_t>(side)];
      for (int lane : chains[static_cast<size_t>(side)]) {
        if (!layout_.lanes[static_cast<size_t>(lane)].is_intersection) pair_lane_[static_cast<size_t>(lane)] = 1;
      }
    }
    pair_x_ = pair_spawn_[0].index;
    pair_y_ = pair_spawn_[1].index;
    pair_zone_ = z;
    pair_point_s_ = point_s;
    pair_cross_sin_ = cross_sin;
    pair_step_ = std::max(0, std::max(pair_spawn_step_[0], pair_spawn_step_[1]));
    return true;
  }
  return false;
}

void TrafficSimulator::spawn_interaction_pair() {
  for (size_t m = 0; m < pair_spawn_.size(); ++m) {
    if (step_ != pair_spawn_step_[m]) continue;
    const int index = pair_spawn_[m].index;
    Agent& agent = agents_[static_cast<size_t>(index)];
    agent = pair_spawn_[m];
    agent.active = true;
    update_pose(agent);
    register_agent(index);
  }
}

bool TrafficSimulator::soft_yield(int agent_index, int other_index, int z, double z0, double z1, double w0,
                                  double w1, double* accel) const {
  const bool merge = layout_.zones[static_cast<size_t>(z)].kind == ZoneKind::kMerge;
  const Agent& me = agents_[static_cast<size_t>(agent_index)];
  const Agent& other = agents_[static_cast<size_t>(other_index)];
  double d = 0.0;        // what this driver still covers before the point it must not reach early
  double d_other = 0.0;  // what the other covers until that point is free
  if (merge) {
    // Reach the common end only when the other is a following distance beyond it.
    const double rx = z1 - me.S;
    const double ry = w1 - other.S;
    const double need = 0.5 * (me.length + other.length) + me.params.min_gap;
    if (rx - ry >= need) return false;  // the other is ahead: follow it (the usual merge rule)
    d = rx;
    d_other = ry + need;
  } else if (z != pair_zone_) {
    d = z0 - 0.3 - me.front();
    d_other = w1 + 0.3 - other.rear();
  } else {
    // The conflict point itself: this driver's front stays short of its side of the other's
    // path until the other's rear has passed this driver's side of it.
    const int me_side = agent_index == pair_x_ ? 0 : 1;
    const ConflictZone& zone = layout_.zones[static_cast<size_t>(pair_zone_)];
    const double start = z0 - zone.begin[static_cast<size_t>(me_side)];
    const double ostart = w0 - zone.begin[static_cast<size_t>(1 - me_side)];
    // Where the footprints stop touching, for paths crossing at the angle of the point.
    const double sin_a = std::max(0.3, pair_cross_sin_);
    const double cos_a = std::sqrt(std::max(0.0, 1.0 - sin_a * sin_a));
    const double hold = start + pair_point_s_[static_cast<size_t>(me_side)] -
                        (0.5 * other.width + 0.5 * me.width * cos_a) / sin_a - 0.8;
    const double clear = ostart + pair_point_s_[static_cast<size_t>(1 - me_side)] +
                         (0.5 * me.width + 0.5 * other.width * cos_a) / sin_a + 0.8;
    d_other = clear - other.rear();
    if (d_other <= 0.0) {
      *accel = kInf;  // the other has passed
      return true;
    }
    d = hold - me.front();
    if (d <= 0.05) {
      *accel = kInf;  // too late to hold: clear the point
      return true;
    }
    if (d <= 1.5) {
      *accel = idm_follow(me.params, me.v, std::max(me.v, 1.0), d, 0.0);
      return true;
    }
  }
  if (d <= 1.0) return false;  // at the zone: the simulator's usual rule
  const double t_clear =
      d_other <= 0.0 ? 0.0
                     : time_to_cover(d_other, other.v, other.params.max_accel, std::max(other.cruise_speed, other.v));
  const double t_need = t_clear + config_.interaction.yield_margin_s;
  if (me.v * t_need <= d) {
    *accel = kInf;  // arrives after the other anyway
    return true;
  }
  const double v_target = d / t_need;
  *accel = std::max(-4.5, (v_target - me.v) / 1.0);
  return true;
}

}  // namespace jp::synth
