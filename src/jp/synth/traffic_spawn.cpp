// Populating the simulation: initial traffic along the lanes, inflow at the map edges, parked
// cars, lane blockers and static objects.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "jp/synth/traffic_sim.h"
#include "jp/synth/traffic_sim_internal.h"

namespace jp::synth {

namespace {

struct Footprint2 {
  double length;
  double width;
};

Footprint2 sample_size(av2::ObjectType type, AgentClass agent_class, Rng& rng) {
  using av2::ObjectType;
  switch (type) {
    case ObjectType::kBus: return {rng.uniform(11.0, 13.0), rng.uniform(2.5, 2.6)};
    case ObjectType::kMotorcyclist: return {rng.uniform(2.0, 2.3), rng.uniform(0.8, 0.9)};
    case ObjectType::kCyclist: return {rng.uniform(1.7, 1.9), rng.uniform(0.6, 0.7)};
    case ObjectType::kPedestrian: return {0.6, 0.6};
    case ObjectType::kRiderlessBicycle: return {rng.uniform(1.6, 1.8), rng.uniform(0.5, 0.6)};
    case ObjectType::kConstruction: return {rng.uniform(0.4, 1.4), rng.uniform(0.4, 0.6)};
    case ObjectType::kStatic: return {rng.uniform(0.5, 1.2), rng.uniform(0.5, 0.8)};
    case ObjectType::kBackground: return {rng.uniform(0.3, 0.8), rng.uniform(0.3, 0.6)};
    case ObjectType::kUnknown: return {rng.uniform(0.4, 1.0), rng.uniform(0.4, 0.8)};
    default:
      (void)agent_class;
      return {rng.uniform(4.2, 5.0), rng.uniform(1.8, 1.98)};
  }
}

}  // namespace

int TrafficSimulator::new_agent(AgentClass agent_class, av2::ObjectType type) {
  Agent agent;
  agent.index = static_cast<int>(agents_.size());
  agent.agent_class = agent_class;
  agent.object_type = type;
  const Footprint2 size = sample_size(type, agent_class, rng_);
  agent.length = size.length;
  agent.width = size.width;
  agent.params = sample_driver(agent_class, rng_);
  agent.active = true;
  agent.record = static_cast<int>(records_.size());
  AgentRecord record;
  record.object_type = type;
  record.agent_class = agent_class;
  record.length = agent.length;
  record.width = agent.width;
  records_.push_back(record);
  record_of_agent_.push_back(agent.record);
  agents_.push_back(std::move(agent));
  return static_cast<int>(agents_.size()) - 1;
}

bool TrafficSimulator::space_free(Vec2 p, double radius) const {
  for (const Agent& other : agents_) {
    if (!other.active) continue;
    const double r = 0.5 * std::hypot(other.length, other.width);
    if (squared_norm(other.p - p) < (r + radius) * (r + radius)) return false;
  }
  return true;
}

int TrafficSimulator::pick_destination(AgentClass agent_class, int lane) {
  const SimLane& start = layout_.lanes[static_cast<size_t>(lane)];
  const double heading = start.heading_L.back();
  std::vector<double> weights(layout_.exit_groups.size(), 0.0);
  double total = 0.0;
  for (size_t g = 0; g < layout_.exit_groups.size(); ++g) {
    if (!std::isfinite(layout_.cost(agent_class, static_cast<int>(g), lane))) continue;
    const SimLane& exit = layout_.lanes[static_cast<size_t>(layout_.exit_groups[g].lanes.front())];
    const double turn = std::abs(angle_diff(exit.heading_L.back(), heading));
    double w = turn < 0.5 ? 2.2 : (turn > 2.6 ? 0.0 : 1.0);
    if (agent_class == AgentClass::kBus && turn >= 0.5) w = 0.0;
    weights[g] = w;
    total += w;
  }
  if (total <= 0.0) return -1;
  return static_cast<int>(rng_.weighted_index(weights));
}

bool TrafficSimulator::start_on_lane(Agent& agent, int lane, double s, int dest_group) {
  agent.lane_bound = true;
  agent.dest_group = dest_group;
  agent.S = s;
  build_route(agent, lane, s);
  update_pose(agent);
  return true;
}

void TrafficSimulator::seed_static_objects() {
  using av2::ObjectType;
  for (const PlacementSpot& spot : layout_.spots) {
    if (spot.on_road && spot.max_length >= 4.0) {
      if (!rng_.bernoulli(config_.parking_occupancy)) continue;
      const int index = new_agent(AgentClass::kStatic, ObjectType::kVehicle);
      Agent& agent = agents_[static_cast<size_t>(index)];
      agent.length = std::min(agent.length, spot.max_length);
      records_[static_cast<size_t>(agent.record)].length = agent.length;
      agent.is_static = true;
      const Vec2 axis = unit_from_angle(spot.heading);
      agent.p = spot.center_L + rng_.uniform(-0.4, 0.4) * axis + rng_.uniform(-0.1, 0.1) * rot90(axis);
      agent.heading = wrap_angle(spot.heading + rng_.normal(0.0, 0.02));
      continue;
    }
    if (spot.on_road) {
      if (!rng_.bernoulli(0.8)) continue;
      const int index = new_agent(AgentClass::kStatic, ObjectType::kConstruction);
      Agent& agent = agents_[static_cast<size_t>(index)];
      agent.length = std::min(agent.length, 0.5);
      agent.width = std::min(agent.width, 0.5);
      records_[static_cast<size_t>(agent.record)].length = agent.length;
      records_[static_cast<size_t>(agent.record)].width = agent.width;
      agent.is_static = true;
      agent.p = spot.center_L;
      agent.heading = rng_.uniform(-std::numbers::pi, std::numbers::pi);
      continue;
    }
    const double u = rng_.uniform();
    if (u < 0.04 * config_.pedestrian_level) {
      const int index = new_agent(AgentClass::kPedestrian, ObjectType::kPedestrian);
      Agent& agent = agents_[static_cast<size_t>(index)];
      agent.is_static = true;
      agent.is_pedestrian = true;
      agent.p = spot.center_L;
      agent.heading = rng_.uniform(-std::numbers::pi, std::numbers::pi);
      continue;
    }
    if (!rng_.bernoulli(config_.static_object_rate)) continue;
    static constexpr ObjectType kTypes[] = {ObjectType::kStatic, ObjectType::kBackground,
                                            ObjectType::kRiderlessBicycle, ObjectType::kConstruction,
                                            ObjectType::kUnknown};
    static constexpr double kWeights[] = {0.35, 0.15, 0.3, 0.15, 0.05};
    const ObjectType type = kTypes[rng_.weighted_index(kWeights)];
    const int index = new_agent(AgentClass::kStatic, type);
    Agent& agent = agents_[static_cast<size_t>(index)];
    agent.length = std::min(agent.length, spot.max_length);
    agent.width = std::min(agent.width, spot.max_width);
    records_[static_cast<size_t>(agent.record)].length = agent.length;
    records_[static_cast<size_t>(agent.record)].width = agent.width;
    agent.is_static = true;
    agent.p = spot.center_L;
    agent.heading = type == ObjectType::kRiderlessBicycle
                        ? wrap_angle(spot.heading + rng_.normal(0.0, 0.1))
                        : rng_.uniform(-std::numbers::pi, std::numbers::pi);
  }
  for (const LaneBlocker& blocker : layout_.blockers) {
    const int index = new_agent(AgentClass::kCar, ObjectType::kVehicle);
    Agent& agent = agents_[static_cast<size_t>(index)];
    agent.length = rng_.uniform(5.0, 7.0);
    agent.width = rng_.uniform(2.0, 2.2);
    records_[static_cast<size_t>(agent.record)].length = agent.length;
    records_[static_cast<size_t>(agent.record)].width = agent.width;
    agent.is_static = true;
    agent.lane_bound = true;
    agent.S = blocker.s;
    agent.route[0] = blocker.lane;
    agent.route_start[0] = 0.0;
    agent.route_len = 1;
    update_pose(agent);
  }
  // Spots of different kinds can lie close together (a randomly turned sidewalk object next to
  // a parked car): an object whose footprint touches one placed before it is left out.
  auto footprint = [](const Agent& a) {
    Footprint f;
    f.center = a.p;
    f.heading = a.heading;
    f.is_disc = a.is_pedestrian;
    f.half_length = 0.5 * (a.is_pedestrian ? a.width : a.length);
    f.half_width = 0.5 * a.width;
    return f;
  };
  for (size_t i = 0; i < agents_.size(); ++i) {
    Agent& agent = agents_[i];
    for (size_t j = 0; j < i && agent.active; ++j) {
      if (agents_[j].active && footprints_overlap(footprint(agent), footprint(agents_[j]))) {
        agent.active = false;
      }
    }
  }
  for (Agent& agent : agents_) {
    if (agent.is_static) records_[static_cast<size_t>(agent.record)].is_static = true;
  }
}

void TrafficSimulator::seed_initial_traffic() {
  using av2::LaneType;
  using av2::ObjectType;
  const double level = config_.traffic_level;
  for (int l = 0; l < static_cast<int>(layout_.lanes.size()); ++l) {
    const SimLane& lane = layout_.lanes[static_cast<size_t>(l)];
    if (lane.is_intersection) continue;
    if (!pair_lane_.empty() && pair_lane_[static_cast<size_t>(l)] != 0) continue;  // interaction pair's approach
    const bool bike_lane = lane.lane_type == LaneType::kBike;
    const bool bus_lane = lane.lane_type == LaneType::kBus;
    const double mean_gap = bike_lane ? 90.0 : (bus_lane ? 120.0 : 18.0 + 60.0 * (1.0 - level));
    double s = lane.length - rng_.uniform(0.0, mean_gap);
    while (s > 2.0) {
      AgentClass agent_class = AgentClass::kCar;
      ObjectType type = ObjectType::kVehicle;
      if (bike_lane) {
        agent_class = AgentClass::kBike;
        type = ObjectType::kCyclist;
      } else if (bus_lane) {
        agent_class = AgentClass::kBus;
        type = ObjectType::kBus;
      } else {
        const bool rightmost = lane.right_same < 0;
        const double u = rng_.uniform();
        if (rightmost && lane.rank != 5 && u < config_.bus_share) {
          agent_class = AgentClass::kBus;
          type = ObjectType::kBus;
        } else if (rightmost && u < config_.bus_share + config_.bike_share * 0.5) {
          agent_class = AgentClass::kBike;
          type = ObjectType::kCyclist;
        } else if (u > 1.0 - config_.motorcycle_share) {
          type = ObjectType::kMotorcyclist;
        }
      }
      const double half = agent_class == AgentClass::kBus ? 6.0 : 2.5;
      bool ok = s - half > 0.5;
      for (int z : lane.zones) {
        const ConflictZone& zone = layout_.zones[static_cast<size_t>(z)];
        const int side = zone.lane[0] == l ? 0 : 1;
        if (s + half + 2.0 > zone.begin[static_cast<size_t>(side)] &&
            s - half - 2.0 < zone.end[static_cast<size_t>(side)]) {
          ok = false;
        }
      }
      for (int c : lane.crossings) {
        const LaneCrossing& crossing = layout_.crossings[static_cast<size_t>(c)];
        if (s + half + 1.0 > crossing.s_begin && s - half - 1.0 < crossing.s_end) ok = false;
      }
      Vec2 p;
      double h = 0.0;
      lane.pose_at(s, 0.0, &p, &h);
      if (ok && !space_free(p, half + 1.0)) ok = false;
      const int dest = ok ? pick_destination(agent_class, l) : -1;
      if (dest >= 0) {
        const int index = new_agent(agent_class, type);
        Agent& agent = agents_[static_cast<size_t>(index)];
        start_on_lane(agent, l, s, dest);
        double v = desired_speed_initial(agent, lane);
        agent.v = v;
        s -= agent.length;
      }
      s -= 2.0 + rng_.exponential(mean_gap);
    }
  }
  // Settle speeds to the gaps (IDM equilibrium) and to stop lines ahead.
  rebuild_registry();
  for (int i = 0; i < static_cast<int>(agents_.size()); ++i) {
    Agent& agent = agents_[static_cast<size_t>(i)];
    if (!agent.active || !agent.lane_bound || agent.is_static) continue;
    double gap = 0.0;
    double v_lead = 0.0;
    int leader = -1;
    if (find_leader(i, &gap, &v_lead, &leader)) {
      agent.v = std::min(agent.v, std::max(0.0, (gap - agent.params.min_gap) / agent.params.time_headway));
    }
    for (int k = agent.route_pos; k < agent.route_len; ++k) {
      const SimLane& lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(k)])];
      if (lane.stop_s < 0.0) continue;
      const double dist = agent.route_start[static_cast<size_t>(k)] + lane.stop_s - agent.front();
      if (dist > 0.0) {
        agent.v = std::min(agent.v, std::sqrt(2.0 * agent.params.comfort_decel * std::max(0.0, dist - 2.0)));
      }
      break;
    }
  }
  // Pedestrians already walking.
  for (int path = 0; path < static_cast<int>(layout_.ped_paths.size()); ++path) {
    if (!rng_.bernoulli(0.45 * config_.pedestrian_level)) continue;
    const double length = polyline_length(layout_.ped_paths[static_cast<size_t>(path)].points_L);
    spawn_pedestrian(path, rng_.uniform(0.0, 0.9 * length), true);
  }
  // Inflow processes.
  next_arrival_s_.assign(layout_.entry_lanes.size(), 0.0);
  entry_rate_scale_.assign(layout_.entry_lanes.size(), 1.0);
  for (size_t e = 0; e < layout_.entry_lanes.size(); ++e) {
    next_arrival_s_[e] = rng_.exponential(4.0);
    entry_rate_scale_[e] = rng_.uniform(0.5, 1.5);
  }
  ped_next_arrival_s_.assign(layout_.ped_paths.size(), 0.0);
  for (size_t path = 0; path < layout_.ped_paths.size(); ++path) {
    ped_next_arrival_s_[path] = rng_.exponential(1.0 / std::max(1e-3, 0.012 * config_.pedestrian_level));
  }
}

double TrafficSimulator::desired_speed_initial(const Agent& agent, const SimLane& lane) {
  double limit = lane.speed_limit * agent.params.speed_factor;
  if (agent.params.desired_speed > 0.0) limit = std::min(limit, agent.params.desired_speed);
  if (lane.max_curvature > 1e-4) {
    limit = std::min(limit, std::sqrt(agent.params.lateral_accel / lane.max_curvature));
  }
  return limit * rng_.uniform(0.75, 1.0);
}

void TrafficSimulator::spawn_inflow() {
  using av2::LaneType;
  using av2::ObjectType;
  for (size_t e = 0; e < layout_.entry_lanes.size(); ++e) {
    if (time_s_ < next_arrival_s_[e]) continue;
    const int l = layout_.entry_lanes[e];
    // Interaction mode: no inflow on the pair's approaches (nobody ahead of a member, nobody
    // right behind it that the other member would have to wait for).
    if (!pair_lane_.empty() && pair_lane_[static_cast<size_t>(l)] != 0) continue;
    const SimLane& lane = layout_.lanes[static_cast<size_t>(l)];
    AgentClass agent_class = AgentClass::kCar;
    ObjectType type = ObjectType::kVehicle;
    double rate = config_.traffic_level * 0.12 * entry_rate_scale_[e];
    if (lane.lane_type == LaneType::kBike) {
      agent_class = AgentClass::kBike;
      type = ObjectType::kCyclist;
      rate = 0.04;
    } else if (lane.lane_type == LaneType::kBus) {
      agent_class = AgentClass::kBus;
      type = ObjectType::kBus;
      rate = 0.02;
    } else {
      const double u = rng_.uniform();
      const bool rightmost = lane.right_same < 0;
      if (rightmost && lane.rank != 5 && u < config_.bus_share) {
        agent_class = AgentClass::kBus;
        type = ObjectType::kBus;
      } else if (rightmost && u < config_.bus_share + config_.bike_share) {
        agent_class = AgentClass::kBike;
        type = ObjectType::kCyclist;
      } else if (u > 1.0 - config_.motorcycle_share) {
        type = ObjectType::kMotorcyclist;
      }
    }
    const int dest = pick_destination(agent_class, l);
    if (dest < 0) {
      next_arrival_s_[e] = time_s_ + rng_.exponential(1.0 / rate);
      continue;
    }
    // Space at the lane start: the nearest agent on this lane and the speed it allows.
    double nearest_rear = 1e9;
    double nearest_v = 0.0;
    for (const Registration& reg : registry_[static_cast<size_t>(l)]) {
      const Agent& other = agents_[static_cast<size_t>(reg.agent)];
      const double rear = reg.s - 0.5 * other.length;
      if (rear < nearest_rear) {
        nearest_rear = rear;
        nearest_v = other.v;
      }
    }
    const double half = agent_class == AgentClass::kBus ? 6.5 : 2.6;
    const double gap = nearest_rear - 2.0 * half;
    if (gap < 8.0) continue;  // wait for space
    const int index = new_agent(agent_class, type);
    Agent& agent = agents_[static_cast<size_t>(index)];
    start_on_lane(agent, l, 0.5 * agent.length + 0.2, dest);
    double v = desired_speed_initial(agent, lane);
    v = std::min(v, std::max(0.0, (gap - agent.params.min_gap) / agent.params.time_headway));
    v = std::min(v, nearest_v + std::sqrt(2.0 * agent.params.comfort_decel * std::max(0.0, gap - agent.params.min_gap)));
    agent.v = v;
    register_agent(index);
    next_arrival_s_[e] = time_s_ + rng_.exponential(1.0 / rate);
  }
  for (size_t path = 0; path < layout_.ped_paths.size(); ++path) {
    if (time_s_ < ped_next_arrival_s_[path]) continue;
    spawn_pedestrian(static_cast<int>(path), 0.0, false);
    ped_next_arrival_s_[path] =
        time_s_ + rng_.exponential(1.0 / std::max(1e-3, 0.012 * config_.pedestrian_level));
  }
}

}  // namespace jp::synth
