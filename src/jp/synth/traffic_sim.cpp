#include "jp/synth/traffic_sim.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>

#include "jp/synth/traffic_sim_internal.h"

namespace jp::synth {

namespace {

constexpr double kDt = kSimStepS;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kZoneHorizon = 60.0;      // m ahead in which conflict zones are negotiated
constexpr size_t kDecisionCapacity = 1 << 14;

uint64_t decision_key(int zone, int a, int b) {
  const auto lo = static_cast<uint64_t>(std::min(a, b));
  const auto hi = static_cast<uint64_t>(std::max(a, b));
  return (static_cast<uint64_t>(zone) << 40) ^ (lo << 20) ^ hi ^ (uint64_t{1} << 63);
}

double desired_speed(const DriverParams& p, const SimLane& lane) {
  double limit = lane.speed_limit * p.speed_factor;
  if (p.desired_speed > 0.0) limit = std::min(limit, p.desired_speed);
  if (lane.max_curvature > 1e-4) limit = std::min(limit, std::sqrt(p.lateral_accel / lane.max_curvature));
  return limit;
}

}  // namespace

TrafficSimulator::TrafficSimulator(const RoadLayout& layout, const SimConfig& config, Rng rng)
    : layout_(layout), config_(config), rng_(rng) {}

TrafficSimulator::~TrafficSimulator() = default;

SimulationResult TrafficSimulator::run() {
  warmup_steps_ = static_cast<int>(std::lround(config_.warmup_s / kDt));
  registry_.assign(layout_.lanes.size(), {});
  for (auto& list : registry_) list.reserve(16);
  crosswalk_peds_.assign(layout_.crosswalks.size(), {});
  crosswalk_crossings_.assign(layout_.crosswalks.size(), {});
  for (int c = 0; c < static_cast<int>(layout_.crossings.size()); ++c) {
    crosswalk_crossings_[static_cast<size_t>(layout_.crossings[static_cast<size_t>(c)].crosswalk)].push_back(c);
  }
  decision_keys_.assign(kDecisionCapacity, 0);
  decision_value_.assign(kDecisionCapacity, 0);
  decision_step_.assign(kDecisionCapacity, INT_MIN);
  decision_count_ = 0;
  agents_.reserve(256);
  records_.reserve(192);
  accel_.reserve(256);

  step_ = -warmup_steps_;
  time_s_ = 0.0;
  seed_static_objects();
  const bool no_pair = config_.interaction.enabled && !plan_interaction_pair();
  seed_initial_traffic();

  for (int step = -warmup_steps_; step < av2::kNumTimesteps; ++step) {
    if (no_pair && config_.interaction.stop_without_pair) break;  // the caller discards this run
    step_ = step;
    time_s_ = (step + warmup_steps_) * kDt;
    rebuild_registry();
    accel_.assign(agents_.size(), 0.0);
    leader_gap_cur_.assign(agents_.size(), kInf);
    const int n = static_cast<int>(agents_.size());
    for (Agent& agent : agents_) {
      if (agent.active && agent.lane_bound && !agent.is_static) refresh_cache(agent);
    }
    for (int i = 0; i < n; ++i) {
      const Agent& agent = agents_[static_cast<size_t>(i)];
      if (agent.active && agent.lane_bound && !agent.is_static) accel_[static_cast<size_t>(i)] = vehicle_acceleration(i);
    }
    for (int i = 0; i < n; ++i) {
      const Agent& agent = agents_[static_cast<size_t>(i)];
      if (agent.active && agent.lane_bound && !agent.is_static && (step + i) % 5 == 0) {
        consider_lane_change(i);
      }
    }
    step_pedestrians();
    for (int i = 0; i < n; ++i) {
      Agent& agent = agents_[static_cast<size_t>(i)];
      if (!agent.active || !agent.lane_bound || agent.is_static) continue;
      integrate_vehicle(agent, accel_[static_cast<size_t>(i)]);
      if (!agent.active) continue;
      update_stop_state(agent);
      track_zone_passes(i);
    }
    if (!pair_spawn_.empty()) spawn_interaction_pair();
    spawn_inflow();
    for (Agent& agent : agents_) {
      if (agent.active && agent.lane_bound) update_pose(agent);
    }
    if (step >= 0) record(step);
  }
  finish_interactions();

  // Keep the agents seen during the recorded window.
  SimulationResult result;
  std::vector<int> remap(records_.size(), -1);
  for (size_t r = 0; r < records_.size(); ++r) {
    if (records_[r].first_step < 0) continue;
    remap[r] = static_cast<int>(result.agents.size());
    result.agents.push_back(records_[r]);
  }
  for (const Interaction& interaction : interactions_) {
    const int a = record_of_agent_[static_cast<size_t>(interaction.agent_a)];
    const int b = record_of_agent_[static_cast<size_t>(interaction.agent_b)];
    if (a < 0 || b < 0 || remap[static_cast<size_t>(a)] < 0 || remap[static_cast<size_t>(b)] < 0) continue;
    Interaction out = interaction;
    out.agent_a = remap[static_cast<size_t>(a)];
    out.agent_b = remap[static_cast<size_t>(b)];
    result.interactions.push_back(out);
  }
  if (pair_x_ >= 0) {
    const int a = remap[static_cast<size_t>(record_of_agent_[static_cast<size_t>(pair_x_)])];
    const int b = remap[static_cast<size_t>(record_of_agent_[static_cast<size_t>(pair_y_)])];
    if (a >= 0 && b >= 0) result.pair = {a, b, pair_zone_, pair_step_};
  }
  return result;
}

// ---------------------------------------------------------------------------------------------
// Registry: which agents occupy or approach each lane.

void TrafficSimulator::rebuild_registry() {
  for (auto& list : registry_) list.clear();
  for (auto& list : crosswalk_peds_) list.clear();
  for (int i = 0; i < static_cast<int>(agents_.size()); ++i) {
    const Agent& agent = agents_[static_cast<size_t>(i)];
    if (!agent.active) continue;
    if (agent.lane_bound) {
      register_agent(i);
    } else if (agent.is_pedestrian && agent.crosswalk >= 0 && agent.ped_state == 2) {
      crosswalk_peds_[static_cast<size_t>(agent.crosswalk)].push_back(i);
    }
  }
}

void TrafficSimulator::register_agent(int agent_index) {
  const Agent& agent = agents_[static_cast<size_t>(agent_index)];
  const double behind = agent.rear() - 1.0;
  const double ahead = agent.S + kZoneHorizon + 4.0 * agent.v;
  for (int k = 0; k < agent.route_len; ++k) {
    const double start = agent.route_start[static_cast<size_t>(k)];
    const SimLane& lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(k)])];
    if (start + lane.length < behind) continue;
    if (start > ahead) break;
    registry_[static_cast<size_t>(agent.route[static_cast<size_t>(k)])].push_back(
        {agent_index, k, agent.S - start});
  }
  if (agent.lc_active && (agent.S - agent.lc_S0) / agent.lc_len < 0.7) {
    const int cur = agent.route[static_cast<size_t>(agent.route_pos)];
    const SimLane& lane = layout_.lanes[static_cast<size_t>(cur)];
    const int ghost = agent.lc_side > 0 ? lane.right_same : lane.left_same;
    if (ghost >= 0) {
      const double s_cur = agent.S - agent.route_start[static_cast<size_t>(agent.route_pos)];
      const double ratio = layout_.lanes[static_cast<size_t>(ghost)].length / lane.length;
      registry_[static_cast<size_t>(ghost)].push_back({agent_index, -1, s_cur * ratio});
    }
  }
}

bool TrafficSimulator::find_leader(int agent_index, double* gap, double* v_lead,
                                   int* leader) const {
  const Agent& agent = agents_[static_cast<size_t>(agent_index)];
  const double front = agent.front();
  const double horizon = 50.0 + 3.5 * agent.v;
  double best = kInf;
  for (int k = agent.route_pos; k < agent.route_len; ++k) {
    const double start = agent.route_start[static_cast<size_t>(k)];
    if (start - agent.S > horizon) break;
    const int lane_index = agent.route[static_cast<size_t>(k)];
    const double length = layout_.lanes[static_cast<size_t>(lane_index)].length;
    for (const Registration& reg : registry_[static_cast<size_t>(lane_index)]) {
      if (reg.agent == agent_index) continue;
      const Agent& other = agents_[static_cast<size_t>(reg.agent)];
      const double half = 0.5 * other.length;
      if (reg.s + half < 0.0 || reg.s - half > length) continue;  // not on this lane
      const double center = start + reg.s;
      if (center <= agent.S) continue;
      const double g = center - half - front;
      if (g < best) {
        best = g;
        *v_lead = other.v;
        *leader = reg.agent;
      }
    }
  }
  // While changing lanes, whoever is ahead in the lane being left still counts.
  if (agent.lc_active && (agent.S - agent.lc_S0) / agent.lc_len < 0.7) {
    const int cur = agent.route[static_cast<size_t>(agent.route_pos)];
    const SimLane& lane = layout_.lanes[static_cast<size_t>(cur)];
    const int ghost = agent.lc_side > 0 ? lane.right_same : lane.left_same;
    if (ghost >= 0) {
      const SimLane& ghost_lane = layout_.lanes[static_cast<size_t>(ghost)];
      const double s_cur = agent.S - agent.route_start[static_cast<size_t>(agent.route_pos)];
      const double s_ghost = s_cur * ghost_lane.length / lane.length;
      auto scan = [&](int lane_index, double offset) {
        for (const Registration& reg : registry_[static_cast<size_t>(lane_index)]) {
          if (reg.agent == agent_index) continue;
          const Agent& other = agents_[static_cast<size_t>(reg.agent)];
          const double rel = reg.s + offset - s_ghost;
          if (rel <= 0.0) continue;
          const double g = rel - 0.5 * other.length - 0.5 * agent.length;
          if (g < best) {
            best = g;
            *v_lead = other.v;
            *leader = reg.agent;
          }
        }
      };
      scan(ghost, 0.0);
      if (agent.route_pos + 1 < agent.route_len) {
        const SimLane& next = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(agent.route_pos + 1)])];
        const int ghost_next = agent.lc_side > 0 ? next.right_same : next.left_same;
        if (ghost_next >= 0) scan(ghost_next, ghost_lane.length);
      }
    }
  }
  *gap = best;
  return best < kInf;
}

// ---------------------------------------------------------------------------------------------
// Longitudinal control.

double TrafficSimulator::vehicle_acceleration(int agent_index) {
  Agent& agent = agents_[static_cast<size_t>(agent_index)];
  const DriverParams& p = agent.params;
  const SimLane& lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(agent.route_pos)])];
  const double v = agent.v;
  const double v0 = desired_speed(p, lane);
  const double front = agent.front();
  Constraint c;
  c.take(idm_free(p, v, v0), -1, false, InteractionKind::kYield);

  // Lower speeds ahead (speed limits, curves): decelerate in time.
  const double look = v * v / (2.0 * 1.0) + 20.0;
  for (int k = agent.route_pos + 1; k < agent.route_len; ++k) {
    const double d = agent.route_start[static_cast<size_t>(k)] - agent.S;
    if (d > look) break;
    const double vk = desired_speed(p, layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(k)])]);
    if (v > vk) c.take((vk * vk - v * v) / (2.0 * std::max(d, 1.0)) - 0.1, -1, false, InteractionKind::kYield);
  }

  double gap = kInf;
  double v_lead = 0.0;
  int leader = -1;
  if (find_leader(agent_index, &gap, &v_lead, &leader)) {
    if (agents_[static_cast<size_t>(leader)].is_static) {
      // Stop well behind a standing vehicle, leaving room to pull out around it.
      DriverParams q = p;
      q.min_gap = std::max(p.min_gap, 10.0);
      c.take(idm_follow(q, v, v0, gap, v_lead), leader, false, InteractionKind::kYield);
    } else {
      c.take(idm_follow(p, v, v0, gap, v_lead), leader, false, InteractionKind::kYield);
    }
  }
  leader_gap_ = gap;
  leader_v_ = v_lead;
  leader_gap_cur_[static_cast<size_t>(agent_index)] = gap;
  if (agent.stop_S < kInf) {
    c.take(idm_follow(p, v, v0, agent.stop_S - front, 0.0), -1, false, InteractionKind::kYield);
  }

  zone_constraint(agent_index, &c);
  crosswalk_constraint(agent_index, &c);

  const double a = std::clamp(c.accel, -kMaxBrake, p.max_accel);
  const bool yielding = c.is_yield && c.partner >= 0 && (a < -0.3 || v < 1.0);
  const bool following = !c.is_yield && c.partner >= 0 && a < -1.0 &&
                         !agents_[static_cast<size_t>(c.partner)].is_static;
  if (c.is_yield && v < 0.5) {
    agent.wait_s += kDt;
  } else if (v > 2.0) {
    agent.wait_s = 0.0;
  }
  if (yielding || following) {
    const InteractionKind kind = yielding ? c.kind : InteractionKind::kFollow;
    if (agent.yield_partner != c.partner || agent.yield_kind != kind) {
      close_yield(agent);
      agent.yield_partner = c.partner;
      agent.yield_kind = kind;
      agent.yield_begin = step_;
    }
  } else if (agent.yield_partner >= 0) {
    close_yield(agent);
  }
  return a;
}

double TrafficSimulator::stop_position(const Agent& agent, int* lane_out) const {
  const double front = agent.front();
  for (int k = agent.route_pos; k < agent.route_len; ++k) {
    const double start = agent.route_start[static_cast<size_t>(k)];
    if (start - front > 80.0) break;
    const int lane_index = agent.route[static_cast<size_t>(k)];
    const SimLane& lane = layout_.lanes[static_cast<size_t>(lane_index)];
    if (lane.stop_s < 0.0) continue;
    const double stop_s = start + lane.stop_s;
    if (front > stop_s + 0.3) continue;
    const double dist = stop_s - front;
    bool required = false;
    if (lane.stop_sign && agent.stop_done_lane != lane_index) required = true;
    if (lane.signal_group >= 0) {
      const auto light = layout_.signal.light(lane.signal_group, time_s_);
      const double v2 = agent.v * agent.v;
      if (light == SignalPlan::Light::kRed) required = required || dist > v2 / (2.0 * 5.5) - 0.5;
      if (light == SignalPlan::Light::kYellow) {
        required = required || dist > v2 / (2.0 * agent.params.comfort_decel);
      }
    }
    if (required) {
      *lane_out = k;
      return stop_s;
    }
    return kInf;
  }
  return kInf;
}

void TrafficSimulator::update_stop_state(Agent& agent) {
  int k = -1;
  const double stop_s = stop_position(agent, &k);
  if (stop_s == kInf || k < 0) {
    agent.stop_timer = 0.0;
    return;
  }
  const int lane_index = agent.route[static_cast<size_t>(k)];
  const SimLane& lane = layout_.lanes[static_cast<size_t>(lane_index)];
  if (!lane.stop_sign || agent.stop_done_lane == lane_index) return;
  if (stop_s - agent.front() < 2.5 && agent.v < 0.2) {
    if (agent.stop_timer == 0.0) agent.stop_arrival_step = std::min(agent.stop_arrival_step, step_);
    agent.stop_timer += kDt;
    if (agent.stop_timer >= agent.params.stop_duration) agent.stop_done_lane = lane_index;
  } else if (agent.v > 0.5) {
    agent.stop_timer = 0.0;
  }
}

// ---------------------------------------------------------------------------------------------
// Right of way at conflict zones.

int TrafficSimulator::zone_rank(const Agent& agent, int lane) const {
  const int rank = layout_.lanes[static_cast<size_t>(lane)].rank;
  return rank > 0 ? rank : agent.movement_rank;
}

bool TrafficSimulator::committed(const Agent& agent, double entry) const {
  if (agent.in_box) return true;
  if (agent.v < 0.5) return false;
  const double dist = entry - agent.front();
  return dist < agent.v * agent.v / (2.0 * agent.params.comfort_decel) + 0.5;
}

void TrafficSimulator::refresh_cache(Agent& agent) {
  int k = -1;
  agent.stop_S = stop_position(agent, &k);
  agent.stop_k = k;
  agent.stop_hold_s = 0.0;
  if (k >= 0) {
    const SimLane& stop_lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(k)])];
    if (stop_lane.signal_group >= 0) agent.stop_hold_s += layout_.signal.time_until_green(stop_lane.signal_group, time_s_);
    if (stop_lane.stop_sign) agent.stop_hold_s += agent.params.stop_duration + 1.5;
  }
  const SimLane& lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(agent.route_pos)])];
  agent.cruise_speed = std::max(3.0, desired_speed(agent.params, lane));
}

double TrafficSimulator::arrival_time(const Agent& agent, double entry) const {
  // Earliest arrival if unobstructed (a stopped driver counts as about to go), plus the time
  // it must still hold at a stop line before the entry.
  double t = time_to_cover(std::max(0.0, entry - agent.front()), agent.v, agent.params.max_accel,
                           agent.cruise_speed);
  if (agent.stop_S < entry) t += agent.stop_hold_s;
  return t;
}

bool TrafficSimulator::decide_first(int x_index, int zone_index, int x_side, double x_begin,
                                    double x_end, int y_index, double y_begin, double y_end) {
  const Agent& x = agents_[static_cast<size_t>(x_index)];
  const Agent& y = agents_[static_cast<size_t>(y_index)];
  const ConflictZone& zone = layout_.zones[static_cast<size_t>(zone_index)];
  const bool x_in = x.front() > x_begin && x.rear() < x_end;
  const bool y_in = y.front() > y_begin && y.rear() < y_end;
  if (x_in && y_in) {
    if (zone.kind == ZoneKind::kMerge) {
      const double rx = x_end - x.S;
      const double ry = y_end - y.S;
      return rx != ry ? rx < ry : x_index < y_index;
    }
    const double dx = x.front() - x_begin;
    const double dy = y.front() - y_begin;
    return dx != dy ? dx > dy : x_index < y_index;
  }
  if (is_interaction_pair(x_index, y_index)) {
    // Interaction mode: deferred until decide_step (neither yields to the other), then the
    // planned order, at every zone the two share.
    if (step_ < config_.interaction.decide_step) return true;
    return x_index == (config_.interaction.lower_index_first ? pair_x_ : pair_y_);
  }
  if (x_in) return true;
  if (y_in) return false;
  if (pair_x_ >= 0) {
    // Interaction mode: others let a pair member pass unless they are already committed.
    const bool x_pair = x_index == pair_x_ || x_index == pair_y_;
    const bool y_pair = y_index == pair_x_ || y_index == pair_y_;
    if (x_pair != y_pair) {
      const Agent& other = x_pair ? y : x;
      if (!committed(other, x_pair ? y_begin : x_begin)) return x_pair;
    }
  }

  const uint64_t key = decision_key(zone_index, x_index, y_index);
  size_t slot = mix64(key) & (kDecisionCapacity - 1);
  bool found = false;
  while (decision_keys_[slot] != 0) {
    if (decision_keys_[slot] == key) {
      found = true;
      const uint8_t value = decision_value_[slot];
      if ((value & 2) != 0 || decision_step_[slot] == step_) {
        return ((value & 1) != 0) == (x_index < y_index);
      }
      break;
    }
    slot = (slot + 1) & (kDecisionCapacity - 1);
  }

  const bool cx = committed(x, x_begin);
  const bool cy = committed(y, y_begin);
  bool x_first = false;
  bool freeze = false;
  if (cx != cy) {
    x_first = cx;
    freeze = true;
  } else if (cx && cy) {
    const double tx = arrival_time(x, x_begin);
    const double ty = arrival_time(y, y_begin);
    x_first = tx != ty ? tx < ty : x_index < y_index;
    freeze = true;
  } else {
    const int x_lane = zone.lane[static_cast<size_t>(x_side)];
    const int y_lane = zone.lane[static_cast<size_t>(1 - x_side)];
    const int rx = zone_rank(x, x_lane);
    const int ry = zone_rank(y, y_lane);
    const bool road_merge = zone.kind == ZoneKind::kMerge &&
                            !layout_.lanes[static_cast<size_t>(x_lane)].is_intersection &&
                            !layout_.lanes[static_cast<size_t>(y_lane)].is_intersection;
    if (road_merge) {
      // Merging: the lower-ranked driver goes first only when clearly ahead.
      const double dist_x = x_end - x.S;
      const double dist_y = y_end - y.S;
      if (rx == ry) {
        x_first = dist_x != dist_y ? dist_x < dist_y : x_index < y_index;
      } else {
        const bool x_low = rx < ry;
        const Agent& low = x_low ? x : y;
        const Agent& high = x_low ? y : x;
        const double r_low = x_low ? dist_x : dist_y;
        const double r_high = x_low ? dist_y : dist_x;
        const double needed = 0.5 * (low.length + high.length) + high.params.min_gap +
                              high.v * low.params.merge_gap + std::max(0.0, high.v - low.v) * 1.0;
        const bool low_first = r_high - r_low > needed;
        x_first = x_low ? low_first : !low_first;
      }
    } else if (rx == ry) {
      if (layout_.control == JunctionControl::kAllWayStop &&
          x.stop_arrival_step != y.stop_arrival_step) {
        x_first = x.stop_arrival_step < y.stop_arrival_step;
      } else {
        const double tx = arrival_time(x, x_begin);
        const double ty = arrival_time(y, y_begin);
        x_first = std::abs(tx - ty) > 1e-9 ? tx < ty : x_index < y_index;
      }
    } else {
      // Gap acceptance: the lower-ranked driver goes only if it clears the zone well before
      // the higher-ranked one arrives.
      const bool x_low = rx < ry;
      const Agent& low = x_low ? x : y;
      const Agent& high = x_low ? y : x;
      const double low_end = x_low ? x_end : y_end;
      const double high_begin = x_low ? y_begin : x_begin;
      const double t_high = arrival_time(high, high_begin);
      const double low_begin = x_low ? x_begin : y_begin;
      double t_low = time_to_cover(low_end - low.rear() + 0.5, low.v,
                                   std::min(low.params.max_accel, 2.0), 8.0);
      if (low.stop_S < low_begin) t_low += low.stop_hold_s;
      // Impatience: accepted gaps shrink while waiting.
      const double margin = low.params.gap_margin * std::max(0.15, 1.0 - low.wait_s / 40.0);
      const bool low_first = t_high > t_low + margin;
      x_first = x_low ? low_first : !low_first;
    }
  }
  if (found || decision_count_ < kDecisionCapacity * 3 / 4) {
    if (!found) ++decision_count_;
    decision_keys_[slot] = key;
    decision_value_[slot] = static_cast<uint8_t>((x_first == (x_index < y_index) ? 1 : 0) | (freeze ? 2 : 0));
    decision_step_[slot] = step_;
  }
  return x_first;
}

void TrafficSimulator::zone_constraint(int agent_index, Constraint* c) {
  const Agent& agent = agents_[static_cast<size_t>(agent_index)];
  const DriverParams& p = agent.params;
  const double front = agent.front();
  const double v = agent.v;
  const SimLane& cur_lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(agent.route_pos)])];
  const double v0 = desired_speed(p, cur_lane);
  // The next stop line not yet passed (vehicles waiting for a gap wait there).
  double stop_line = kInf;
  for (int k = agent.route_pos; k < agent.route_len; ++k) {
    const SimLane& lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(k)])];
    if (lane.stop_s >= 0.0) {
      const double s = agent.route_start[static_cast<size_t>(k)] + lane.stop_s;
      if (front <= s + 0.3) stop_line = s;
      break;
    }
    if (lane.is_intersection) break;
  }
  const int first_k = std::max(0, agent.route_pos - 1);
  for (int k = first_k; k < agent.route_len; ++k) {
    const double start = agent.route_start[static_cast<size_t>(k)];
    if (start - front > kZoneHorizon) break;
    const int lane_index = agent.route[static_cast<size_t>(k)];
    const SimLane& lane = layout_.lanes[static_cast<size_t>(lane_index)];
    for (int z : lane.zones) {
      const ConflictZone& zone = layout_.zones[static_cast<size_t>(z)];
      const int side = zone.lane[0] == lane_index ? 0 : 1;
      const int other_lane = zone.lane[static_cast<size_t>(1 - side)];
      const double z0 = start + zone.begin[static_cast<size_t>(side)];
      const double z1 = start + zone.end[static_cast<size_t>(side)];
      if (agent.rear() > z1 + 0.3) continue;
      if (z0 - front > kZoneHorizon) continue;
      for (const Registration& reg : registry_[static_cast<size_t>(other_lane)]) {
        if (reg.agent == agent_index) continue;
        const Agent& other = agents_[static_cast<size_t>(reg.agent)];
        if (reg.route_index < 0) {
          // Someone changing lanes out of the sibling lane still occupies it.
          if (zone.kind == ZoneKind::kDiverge) {
            const double sx = agent.S - start;
            if (reg.s > sx && reg.s - 0.5 * other.length < zone.end[static_cast<size_t>(1 - side)] + 0.3) {
              const double g = (reg.s - sx) - 0.5 * (agent.length + other.length);
              c->take(idm_follow(p, v, v0, g, other.v), reg.agent, false, InteractionKind::kYield);
            }
          }
          continue;
        }
        if (other.is_static) continue;
        const double ostart = other.route_start[static_cast<size_t>(reg.route_index)];
        const double w0 = ostart + zone.begin[static_cast<size_t>(1 - side)];
        const double w1 = ostart + zone.end[static_cast<size_t>(1 - side)];
        if (other.rear() > w1 + 0.3) continue;
        if (w0 - other.front() > kZoneHorizon + 4.0 * other.v) continue;
        if (zone.kind == ZoneKind::kDiverge) {
          const double sx = agent.S - start;
          const double sy = other.S - ostart;
          if (sy > sx) {
            const double g = (sy - sx) - 0.5 * (agent.length + other.length);
            c->take(idm_follow(p, v, v0, g, other.v), reg.agent, false, InteractionKind::kYield);
          }
          continue;
        }
        if (decide_first(agent_index, z, side, z0, z1, reg.agent, w0, w1)) continue;
        double a = kInf;
        if (is_interaction_pair(agent_index, reg.agent) &&
            soft_yield(agent_index, reg.agent, z, z0, z1, w0, w1, &a)) {
          c->take(a, reg.agent, true, InteractionKind::kYield);
          continue;
        }
        if (zone.kind == ZoneKind::kMerge) {
          const double rx = z1 - agent.S;
          const double ry = w1 - other.S;
          if (ry < rx - 0.1) {
            const double g = (rx - ry) - 0.5 * (agent.length + other.length);
            a = idm_follow(p, v, v0, g, other.v);
          } else {
            double target = z0 - 0.3;
            if (stop_line < target) target = stop_line;
            a = front < target ? idm_follow(p, v, v0, target - front, 0.0) : -p.comfort_decel;
          }
        } else {
          double target = z0 - 0.3;
          if (stop_line < target && stop_line - front > v * v / (2.0 * 5.0) - 0.5) target = stop_line;
          if (front < target + 0.2) {
            a = idm_follow(p, v, v0, std::max(0.06, target - front), 0.0);
          } else {
            continue;  // already at the zone: nothing sensible to do but clear it
          }
        }
        c->take(a, reg.agent, true, InteractionKind::kYield);
      }
    }
  }
}

void TrafficSimulator::track_zone_passes(int agent_index) {
  Agent& agent = agents_[static_cast<size_t>(agent_index)];
  // Close passes whose zone the agent has left.
  for (int j = 0; j < agent.num_open_passes;) {
    ZonePass& pass = zone_passes_[static_cast<size_t>(agent.open_passes[static_cast<size_t>(j)])];
    const ConflictZone& zone = layout_.zones[static_cast<size_t>(pass.zone)];
    const int lane = zone.lane[static_cast<size_t>(pass.side)];
    bool still_in = false;
    for (int k = std::max(0, agent.route_pos - 2); k < agent.route_len; ++k) {
      if (agent.route[static_cast<size_t>(k)] != lane) continue;
      const double z1 = agent.route_start[static_cast<size_t>(k)] + zone.end[static_cast<size_t>(pass.side)];
      still_in = agent.rear() < z1;
      break;
    }
    if (!still_in) {
      pass.exit_step = step_;
      agent.open_passes[static_cast<size_t>(j)] = agent.open_passes[static_cast<size_t>(agent.num_open_passes - 1)];
      --agent.num_open_passes;
    } else {
      ++j;
    }
  }
  for (int k = std::max(0, agent.route_pos - 1); k <= agent.route_pos + 1 && k < agent.route_len; ++k) {
    const int lane_index = agent.route[static_cast<size_t>(k)];
    const double start = agent.route_start[static_cast<size_t>(k)];
    for (int z : layout_.lanes[static_cast<size_t>(lane_index)].zones) {
      const ConflictZone& zone = layout_.zones[static_cast<size_t>(z)];
      if (zone.kind == ZoneKind::kDiverge) continue;
      const int side = zone.lane[0] == lane_index ? 0 : 1;
      const double z0 = start + zone.begin[static_cast<size_t>(side)];
      const double z1 = start + zone.end[static_cast<size_t>(side)];
      if (!(agent.front() > z0 && agent.rear() < z1)) continue;
      bool open = false;
      for (int j = 0; j < agent.num_open_passes; ++j) {
        if (zone_passes_[static_cast<size_t>(agent.open_passes[static_cast<size_t>(j)])].zone == z) open = true;
      }
      if (open || agent.num_open_passes >= static_cast<int>(agent.open_passes.size())) continue;
      agent.open_passes[static_cast<size_t>(agent.num_open_passes++)] = static_cast<int>(zone_passes_.size());
      zone_passes_.push_back({z, agent_index, side, step_, INT_MAX});
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Lane changes.

bool TrafficSimulator::find_lane_neighbors(int agent_index, int lane, double s, int* leader,
                                           double* leader_pos, int* follower,
                                           double* follower_pos) const {
  *leader = -1;
  *follower = -1;
  *leader_pos = kInf;
  *follower_pos = -kInf;
  const SimLane& target = layout_.lanes[static_cast<size_t>(lane)];
  auto scan = [&](int lane_index, double offset) {
    for (const Registration& reg : registry_[static_cast<size_t>(lane_index)]) {
      if (reg.agent == agent_index) continue;
      const double pos = reg.s + offset;
      if (pos >= s) {
        if (pos < *leader_pos) {
          *leader_pos = pos;
          *leader = reg.agent;
        }
      } else if (pos > *follower_pos) {
        *follower_pos = pos;
        *follower = reg.agent;
      }
    }
  };
  scan(lane, 0.0);
  for (int next : target.successors) scan(next, target.length);
  for (int prev : target.predecessors) scan(prev, -layout_.lanes[static_cast<size_t>(prev)].length);
  return true;
}

void TrafficSimulator::consider_lane_change(int agent_index) {
  Agent& agent = agents_[static_cast<size_t>(agent_index)];
  if (agent.lc_active || agent.lc_cooldown > 0 || agent.v < 3.0) return;
  if (agent.agent_class == AgentClass::kBike) return;
  if (pair_x_ >= 0 && (agent_index == pair_x_ || agent_index == pair_y_)) return;  // keeps its lane
  const int cur = agent.route[static_cast<size_t>(agent.route_pos)];
  const SimLane& lane = layout_.lanes[static_cast<size_t>(cur)];
  if (!lane.allow_lane_change || lane.is_intersection) return;
  const double s_cur = agent.S - agent.route_start[static_cast<size_t>(agent.route_pos)];
  if (s_cur < 2.0 || s_cur > lane.length - 3.0) return;
  const float cost_cur = layout_.cost(agent.agent_class, agent.dest_group, cur);
  const int lc_cur = std::isfinite(cost_cur) ? static_cast<int>(cost_cur / RoadLayout::kLaneChangeCost) : 99;
  for (int side : {+1, -1}) {
    const int nb = side > 0 ? lane.left_same : lane.right_same;
    if (nb < 0) continue;
    const SimLane& target = layout_.lanes[static_cast<size_t>(nb)];
    if (!class_may_use(agent.agent_class, target.lane_type) || target.is_intersection) continue;
    if (!pair_lane_.empty() && pair_lane_[static_cast<size_t>(nb)] != 0) continue;  // kept free
    const float cost_nb = layout_.cost(agent.agent_class, agent.dest_group, nb);
    if (!std::isfinite(cost_nb)) continue;
    const int lc_nb = static_cast<int>(cost_nb / RoadLayout::kLaneChangeCost);
    if (lc_nb < lc_cur) {
      if (try_lane_change(agent_index, side, true)) return;
    } else if (lc_nb == lc_cur && agent.agent_class == AgentClass::kCar) {
      if (try_lane_change(agent_index, side, false)) return;
    }
  }
}

bool TrafficSimulator::try_lane_change(int agent_index, int side, bool mandatory) {
  Agent& agent = agents_[static_cast<size_t>(agent_index)];
  const int cur = agent.route[static_cast<size_t>(agent.route_pos)];
  const SimLane& lane = layout_.lanes[static_cast<size_t>(cur)];
  const int target_index = side > 0 ? lane.left_same : lane.right_same;
  const SimLane& target = layout_.lanes[static_cast<size_t>(target_index)];
  const double s_cur = agent.S - agent.route_start[static_cast<size_t>(agent.route_pos)];
  const double s_t = s_cur * target.length / lane.length;
  int leader = -1;
  int follower = -1;
  double leader_pos = kInf;
  double follower_pos = -kInf;
  find_lane_neighbors(agent_index, target_index, s_t, &leader, &leader_pos, &follower, &follower_pos);
  const DriverParams& p = agent.params;
  const double v0 = desired_speed(p, target);
  double a_new = idm_free(p, agent.v, v0);
  double gap_lead = kInf;
  if (leader >= 0) {
    const Agent& l = agents_[static_cast<size_t>(leader)];
    gap_lead = leader_pos - s_t - 0.5 * (agent.length + l.length);
    if (gap_lead < 2.0) return false;
    a_new = idm_follow(p, agent.v, v0, gap_lead, l.v);
  }
  double a_follow_new = 0.0;
  double gap_follow = kInf;
  if (follower >= 0) {
    const Agent& f = agents_[static_cast<size_t>(follower)];
    gap_follow = s_t - follower_pos - 0.5 * (agent.length + f.length);
    if (gap_follow < 2.0) return false;
    if (!f.is_pedestrian) {
      a_follow_new = idm_follow(f.params, f.v, desired_speed(f.params, target), gap_follow, agent.v);
    }
  }
  const double b_safe = mandatory ? 3.0 : 1.8;
  if (a_new < -b_safe || a_follow_new < -b_safe) return false;
  if (!mandatory) {
    const double a_cur = accel_[static_cast<size_t>(agent_index)];
    const double a_follow_old = follower >= 0 ? accel_[static_cast<size_t>(follower)] : 0.0;
    const double incentive = a_new - a_cur + p.politeness * (a_follow_new - a_follow_old);
    if (incentive < p.lane_change_threshold) return false;
  }
  Vec2 p_old;
  Vec2 p_new;
  double h_old = 0.0;
  double h_new = 0.0;
  lane.pose_at(s_cur, 0.0, &p_old, &h_old);
  target.pose_at(s_t, 0.0, &p_new, &h_new);
  const double d0 = dot(p_old - p_new, rot90(unit_from_angle(h_new)));
  // Long enough to keep the lateral acceleration below 2 m/s^2 (minimum-jerk peak 5.77 d/T^2);
  // the body must leave the old lane before reaching its leader there, and the whole
  // manoeuvre must end before lane changes stop being allowed (junction approach).
  const double lc_min = std::max(12.0, agent.v * std::sqrt(std::abs(d0) * 5.77 / 2.0));
  double lc_len = std::clamp(agent.v * p.lane_change_time, lc_min, 120.0);
  {
    double allowed = target.length - s_t;
    for (int k = agent.route_pos + 1; k < agent.route_len && allowed < lc_len; ++k) {
      const SimLane& next = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(k)])];
      if (next.is_intersection || !next.allow_lane_change) break;
      allowed += next.length;
    }
    if (allowed < lc_min) return false;
    lc_len = std::min(lc_len, allowed);
    if (leader_gap_cur_[static_cast<size_t>(agent_index)] < 0.7 * lc_len + 1.0) return false;
  }
  // Execute: switch to the target lane now and glide over laterally.
  agent.route[static_cast<size_t>(agent.route_pos)] = target_index;
  agent.route_start[static_cast<size_t>(agent.route_pos)] = agent.S - s_t;
  agent.route_len = agent.route_pos + 1;
  extend_route(agent);
  agent.lc_active = true;
  agent.lc_side = side;
  agent.lc_S0 = agent.S;
  agent.lc_len = lc_len;
  agent.lc_d0 = d0;
  agent.lateral = d0;
  agent.lateral_slope = 0.0;
  for (Registration& reg : registry_[static_cast<size_t>(cur)]) {
    if (reg.agent == agent_index) reg.route_index = -1;
  }
  registry_[static_cast<size_t>(target_index)].push_back({agent_index, agent.route_pos, s_t});
  if (follower >= 0 && gap_follow < 40.0) add_interaction(agent_index, follower, InteractionKind::kCutIn);
  return true;
}

// ---------------------------------------------------------------------------------------------
// Motion.

void TrafficSimulator::replan(Agent& agent) {
  const int cur = agent.route[static_cast<size_t>(agent.route_pos)];
  // Give up the lane change: head for whatever exit the current lane leads to.
  int best_group = -1;
  float best = std::numeric_limits<float>::infinity();
  for (int g = 0; g < static_cast<int>(layout_.exit_groups.size()); ++g) {
    const float cost = layout_.cost(agent.agent_class, g, cur);
    if (cost < best) {
      best = cost;
      best_group = g;
    }
  }
  if (best_group < 0) return;
  agent.dest_group = best_group;
  agent.route_len = agent.route_pos + 1;
  extend_route(agent);
}

void TrafficSimulator::integrate_vehicle(Agent& agent, double accel) {
  double v_new = agent.v + accel * kDt;
  double ds = 0.0;
  if (v_new < 0.0) {
    const double t_stop = accel < 0.0 ? agent.v / -accel : 0.0;
    ds = 0.5 * agent.v * t_stop;
    v_new = 0.0;
  } else {
    ds = 0.5 * (agent.v + v_new) * kDt;
  }
  agent.S += ds;
  agent.v = v_new;
  agent.a = accel;
  while (agent.route_pos + 1 < agent.route_len) {
    const int lane = agent.route[static_cast<size_t>(agent.route_pos)];
    const double end = agent.route_start[static_cast<size_t>(agent.route_pos)] + layout_.lanes[static_cast<size_t>(lane)].length;
    if (agent.S <= end) break;
    ++agent.route_pos;
  }
  // Missed the lane change the destination needed: keep going where this lane leads.
  if (agent.fallback_from >= 0 && agent.route_pos >= agent.fallback_from) replan(agent);
  {
    const int lane_index = agent.route[static_cast<size_t>(agent.route_pos)];
    const SimLane& lane = layout_.lanes[static_cast<size_t>(lane_index)];
    const double s = agent.S - agent.route_start[static_cast<size_t>(agent.route_pos)];
    if (lane.successors.empty() && s + 0.5 * agent.length > lane.length) {
      agent.active = false;  // reached the map edge
      close_yield(agent);
      return;
    }
    if (s > lane.length) {
      if (lane.successors.empty()) {
        agent.active = false;  // left the map
        close_yield(agent);
        return;
      }
      replan(agent);
      if (agent.route_pos + 1 < agent.route_len) {
        ++agent.route_pos;
      } else {
        agent.active = false;
        close_yield(agent);
        return;
      }
    }
    agent.in_box = lane.is_intersection ||
                   (lane.stop_s >= 0.0 && agent.front() > agent.route_start[static_cast<size_t>(agent.route_pos)] + lane.stop_s + 0.3);
  }
  if (agent.lc_active) {
    const double tau = (agent.S - agent.lc_S0) / agent.lc_len;
    if (tau >= 1.0) {
      agent.lc_active = false;
      agent.lateral = 0.0;
      agent.lateral_slope = 0.0;
      agent.lc_cooldown = 30;
    } else {
      agent.lateral = agent.lc_d0 * lane_change_fraction(tau);
      agent.lateral_slope = agent.lc_d0 * lane_change_fraction_slope(tau) / agent.lc_len;
    }
  } else if (agent.lc_cooldown > 0) {
    --agent.lc_cooldown;
  }
}

void TrafficSimulator::update_pose(Agent& agent) {
  if (agent.is_static && !agent.lane_bound) return;
  const int lane_index = agent.route[static_cast<size_t>(agent.route_pos)];
  const SimLane& lane = layout_.lanes[static_cast<size_t>(lane_index)];
  const double s = agent.S - agent.route_start[static_cast<size_t>(agent.route_pos)];
  double h_lane = 0.0;
  lane.pose_at(s, agent.lateral, &agent.p, &h_lane);
  const double slope = agent.lateral_slope;
  agent.heading = wrap_angle(h_lane + std::atan(slope));
  const Vec2 t = unit_from_angle(h_lane);
  agent.vel = agent.v * (t + slope * rot90(t));
}

// ---------------------------------------------------------------------------------------------
// Routing.

int TrafficSimulator::best_successor(const Agent& agent, int lane) const {
  int best = -1;
  float best_cost = std::numeric_limits<float>::infinity();
  for (int s : layout_.lanes[static_cast<size_t>(lane)].successors) {
    if (!class_may_use(agent.agent_class, layout_.lanes[static_cast<size_t>(s)].lane_type)) continue;
    const float cost = layout_.cost(agent.agent_class, agent.dest_group, s);
    if (cost < best_cost) {
      best_cost = cost;
      best = s;
    }
  }
  return best;
}

void TrafficSimulator::build_route(Agent& agent, int first_lane, double s_on_first) {
  agent.route[0] = first_lane;
  agent.route_start[0] = agent.S - s_on_first;
  agent.route_len = 1;
  agent.route_pos = 0;
  extend_route(agent);
}

void TrafficSimulator::extend_route(Agent& agent) {
  // Drop history beyond one lane behind the current one to keep room.
  if (agent.route_pos > 1) {
    const int drop = agent.route_pos - 1;
    for (int k = drop; k < agent.route_len; ++k) {
      agent.route[static_cast<size_t>(k - drop)] = agent.route[static_cast<size_t>(k)];
      agent.route_start[static_cast<size_t>(k - drop)] = agent.route_start[static_cast<size_t>(k)];
    }
    agent.route_len -= drop;
    agent.route_pos -= drop;
  }
  agent.fallback_from = -1;
  while (agent.route_len < kMaxRoute) {
    const int last = agent.route[static_cast<size_t>(agent.route_len - 1)];
    int next = agent.fallback_from < 0 ? best_successor(agent, last) : -1;
    if (next < 0) {
      // The destination needs a lane change first; continue with the lane's natural
      // successor so that leaders, stop lines and conflicts ahead are still seen.
      float best = std::numeric_limits<float>::infinity();
      for (int s : layout_.lanes[static_cast<size_t>(last)].successors) {
        if (!class_may_use(agent.agent_class, layout_.lanes[static_cast<size_t>(s)].lane_type)) continue;
        for (int g = 0; g < static_cast<int>(layout_.exit_groups.size()); ++g) {
          const float cost = layout_.cost(agent.agent_class, g, s);
          if (cost < best) {
            best = cost;
            next = s;
          }
        }
      }
      if (next < 0) break;
      if (agent.fallback_from < 0) agent.fallback_from = agent.route_len;
    }
    agent.route[static_cast<size_t>(agent.route_len)] = next;
    agent.route_start[static_cast<size_t>(agent.route_len)] =
        agent.route_start[static_cast<size_t>(agent.route_len - 1)] + layout_.lanes[static_cast<size_t>(last)].length;
    ++agent.route_len;
  }
  agent.movement_rank = 0;
  for (int k = agent.route_pos; k < agent.route_len; ++k) {
    const SimLane& lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(k)])];
    if (lane.is_intersection) {
      agent.movement_rank = lane.rank;
      break;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Recording and interactions.

void TrafficSimulator::record(int step) {
  for (const Agent& agent : agents_) {
    if (!agent.active || agent.record < 0) continue;
    AgentRecord& rec = records_[static_cast<size_t>(agent.record)];
    TruthState& state = rec.states[static_cast<size_t>(step)];
    state.present = true;
    state.x = agent.p.x;
    state.y = agent.p.y;
    state.heading = wrap_angle(agent.heading);
    state.vx = agent.vel.x;
    state.vy = agent.vel.y;
    if (rec.first_step < 0) rec.first_step = step;
    rec.last_step = step;
  }
}

void TrafficSimulator::add_interaction(int a, int b, InteractionKind kind) {
  interactions_.push_back({a, b, step_, step_, kind});
}

void TrafficSimulator::close_yield(Agent& agent) {
  if (agent.yield_partner < 0) return;
  interactions_.push_back({agent.index, agent.yield_partner, agent.yield_begin, step_, agent.yield_kind});
  agent.yield_partner = -1;
}

void TrafficSimulator::finish_interactions() {
  for (Agent& agent : agents_) close_yield(agent);
  // Agents passing the same conflict zone from its two lanes within a few seconds.
  constexpr int kWindow = 40;  // steps
  for (size_t i = 0; i < zone_passes_.size(); ++i) {
    for (size_t j = i + 1; j < zone_passes_.size(); ++j) {
      const ZonePass& a = zone_passes_[i];
      const ZonePass& b = zone_passes_[j];
      if (a.zone != b.zone || a.side == b.side || a.agent == b.agent) continue;
      const int a_exit = std::min(a.exit_step, av2::kNumTimesteps);
      const int b_exit = std::min(b.exit_step, av2::kNumTimesteps);
      if (a.enter_step > b_exit + kWindow || b.enter_step > a_exit + kWindow) continue;
      interactions_.push_back({a.agent, b.agent, std::min(a.enter_step, b.enter_step),
                               std::max(a_exit, b_exit), InteractionKind::kConflict});
    }
  }
}

}  // namespace jp::synth
