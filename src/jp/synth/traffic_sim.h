// Microscopic traffic simulation on a RoadLayout at 10 Hz: vehicles, buses, motorcyclists and
// cyclists follow routes through the lane graph with IDM car following, speed limits and curve
// speeds; right of way at conflict zones (junction connectors, merges) by rank, commitment,
// first-come-first-served and gap acceptance; lane changes (MOBIL-style discretionary and
// route-mandatory); stop signs and signals; pedestrians on sidewalks and crosswalks, to whom
// vehicles yield; parked cars, lane blockers and static objects.
// The result is noise-free ground truth in the layout frame plus the interactions that happened.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "jp/av2/types.h"
#include "jp/synth/behaviour.h"
#include "jp/synth/rng.h"
#include "jp/synth/road_layout.h"

namespace jp::synth {

struct SimConfig {
  double warmup_s = 7.0;            // simulated before timestep 0 so that traffic is flowing
  double traffic_level = 0.6;       // demand scale 0..1 (seeding density and inflow)
  double pedestrian_level = 0.5;    // pedestrian demand scale 0..1
  double bike_share = 0.08;         // share of cyclists among spawned road users on vehicle lanes
  double bus_share = 0.04;          // share of buses
  double motorcycle_share = 0.02;   // share of motorcyclists
  double parking_occupancy = 0.5;   // probability that a parking spot holds a car
  double static_object_rate = 0.2;  // probability that a furniture spot holds an object
};

// Noise-free state of an agent at one timestep, layout frame.
struct TruthState {
  bool present = false;
  double x = 0.0;        // m
  double y = 0.0;
  double heading = 0.0;  // rad, wrapped to [-pi, pi]
  double vx = 0.0;       // m/s
  double vy = 0.0;
};

struct AgentRecord {
  av2::ObjectType object_type = av2::ObjectType::kUnknown;
  AgentClass agent_class = AgentClass::kStatic;
  double length = 0.0;    // footprint, m (pedestrians: a disc of diameter `width`)
  double width = 0.0;
  bool is_static = false; // never moves (parked, blocker, object)
  std::array<TruthState, av2::kNumTimesteps> states;
  int first_step = -1;    // first / last timestep present, -1 if never
  int last_step = -1;
};

enum class InteractionKind : uint8_t {
  kYield,           // agent_a slowed or waited for agent_b at a conflict
  kConflict,        // both passed the same conflict zone within a few seconds
  kCutIn,           // agent_a changed lanes in front of agent_b
  kPedestrianYield, // vehicle agent_a yielded to pedestrian agent_b
  kFollow,          // agent_a braked hard for agent_b ahead of it
};

struct Interaction {
  int agent_a = -1;
  int agent_b = -1;
  int step_begin = 0;  // timesteps (may be negative: during warm-up)
  int step_end = 0;
  InteractionKind kind = InteractionKind::kYield;
};

struct SimulationResult {
  std::vector<AgentRecord> agents;
  std::vector<Interaction> interactions;
};

class TrafficSimulator {
 public:
  TrafficSimulator(const RoadLayout& layout, const SimConfig& config, Rng rng);
  ~TrafficSimulator();
  TrafficSimulator(const TrafficSimulator&) = delete;
  TrafficSimulator& operator=(const TrafficSimulator&) = delete;
  // Runs the warm-up and the 110 recorded steps; call once.
  SimulationResult run();

  static constexpr int kMaxRoute = 16;

 private:
  struct Agent;
  struct Registration;
  struct Constraint;
  struct ZonePass;

  // Spawning (traffic_spawn.cpp).
  void seed_initial_traffic();
  void seed_static_objects();
  void spawn_inflow();
  int new_agent(AgentClass agent_class, av2::ObjectType type);
  bool start_on_lane(Agent& agent, int lane, double s, int dest_group);
  int pick_destination(AgentClass agent_class, int lane);
  bool space_free(Vec2 p, double radius) const;
  double desired_speed_initial(const Agent& agent, const SimLane& lane);

  // Routing.
  void build_route(Agent& agent, int first_lane, double s_on_first);
  void extend_route(Agent& agent);
  int best_successor(const Agent& agent, int lane) const;

  // Vehicles (traffic_sim.cpp).
  void rebuild_registry();
  void register_agent(int agent_index);
  double vehicle_acceleration(int agent_index);
  void consider_lane_change(int agent_index);
  bool try_lane_change(int agent_index, int side, bool mandatory);
  void integrate_vehicle(Agent& agent, double accel);
  void update_pose(Agent& agent);
  void zone_constraint(int agent_index, Constraint* constraint);
  bool find_leader(int agent_index, double* gap, double* v_lead, int* leader) const;
  bool find_lane_neighbors(int agent_index, int lane, double s, int* leader, double* leader_pos,
                           int* follower, double* follower_pos) const;
  void replan(Agent& agent);
  bool decide_first(int x_index, int zone, int x_side, double x_zone_begin, double x_zone_end,
                    int y_index, double y_zone_begin, double y_zone_end);
  double arrival_time(const Agent& agent, double entry) const;
  bool committed(const Agent& agent, double entry) const;
  int zone_rank(const Agent& agent, int lane) const;
  double stop_position(const Agent& agent, int* lane_out) const;
  void update_stop_state(Agent& agent);
  void refresh_cache(Agent& agent);
  void track_zone_passes(int agent_index);

  // Pedestrians (pedestrian_sim.cpp).
  void spawn_pedestrian(int path, double s, bool initial);
  void pedestrian_pose(const Agent& ped, double s, Vec2* point, Vec2* direction) const;
  void step_pedestrians();
  bool crosswalk_clear_for(const Agent& ped) const;
  void crosswalk_constraint(int agent_index, Constraint* constraint);

  void record(int step);
  void finish_interactions();
  void close_yield(Agent& agent);
  void add_interaction(int a, int b, InteractionKind kind);

  const RoadLayout& layout_;
  SimConfig config_;
  Rng rng_;
  std::vector<Agent> agents_;
  std::vector<std::vector<Registration>> registry_;  // per lane
  std::vector<std::vector<int>> crosswalk_peds_;     // per crosswalk: pedestrians crossing
  std::vector<std::vector<int>> crosswalk_crossings_;  // per crosswalk: its lane crossings
  double leader_gap_ = 0.0;  // leader of the agent being evaluated (for the crosswalk rules)
  double leader_v_ = 0.0;
  std::vector<double> accel_;                        // per agent, this step
  std::vector<double> leader_gap_cur_;               // per agent, gap to its leader this step
  std::vector<double> next_arrival_s_;               // per entry lane, inflow process
  std::vector<double> entry_rate_scale_;             // per entry lane demand factor
  std::vector<double> ped_next_arrival_s_;           // per pedestrian path
  std::vector<uint64_t> decision_keys_;              // frozen right-of-way decisions
  std::vector<uint8_t> decision_value_;   // bit 0: lower index first, bit 1: frozen
  std::vector<int> decision_step_;        // step of an unfrozen decision
  size_t decision_count_ = 0;
  std::vector<ZonePass> zone_passes_;
  std::vector<Interaction> interactions_;
  std::vector<AgentRecord> records_;
  std::vector<int> record_of_agent_;
  int step_ = 0;          // current step; negative during warm-up, 0..109 recorded
  double time_s_ = 0.0;   // seconds since the start of the warm-up
  int warmup_steps_ = 0;
};

}  // namespace jp::synth
