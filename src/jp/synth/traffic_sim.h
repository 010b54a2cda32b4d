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

// Interaction mode (the interaction benchmark, docs/synth.md). Before the warm-up the simulation
// places a pair of cars itself (interaction_plan.cpp): it picks a crossing conflict zone whose two
// lanes are reached from two entry lanes by lane following alone, without a stop sign, a blocker
// or a light that is not green on the way; keeps both approaches free of other traffic; and
// spawns the two cars (during the warm-up) with cruise speeds and entry times such that, driving
// freely, the earlier passes the conflict point (centre 2 m before it) at a timestep in
// [arrive_min_step, arrive_max_step] and the other at most max_arrival_gap_steps later. Others
// let a pair member pass unless already committed. Neither member yields to the other before
// decide_step; from decide_step on, the one named by lower_index_first passes first and the other
// slows down to reach the point where the footprints would touch yield_margin_s after the first
// has left it, stopping only if it must. Nothing before decide_step depends on
// lower_index_first, so both values give the same states up to decide_step - 1.
struct InteractionPlan {
  bool enabled = false;
  bool lower_index_first = true;  // the pair member created first passes first (else the other)
  int decide_step = av2::kNumObservedSteps;
  int arrive_min_step = 64;       // free pass (centre 2 m from the conflict point) of the earlier
  int arrive_max_step = 74;       // member in [min, max] ...
  int max_arrival_gap_steps = 6;  // ... and of the later one at most this many steps after
  double min_speed = 6.5;         // cruise speed of the pair, m/s (curves may lower it)
  double max_speed = 9.5;
  double yield_margin_s = 0.2;    // the yielding member arrives this long after the way is clear
  bool stop_without_pair = false; // end the run at once when no pair can be placed
};

struct SimConfig {
  double warmup_s = 7.0;            // simulated before timestep 0 so that traffic is flowing
  double traffic_level = 0.6;       // demand scale 0..1 (seeding density and inflow)
  double pedestrian_level = 0.5;    // pedestrian demand scale 0..1
  double bike_share = 0.08;         // share of cyclists among spawned road users on vehicle lanes
  double bus_share = 0.04;          // share of buses
  double motorcycle_share = 0.02;   // share of motorcyclists
  double parking_occupancy = 0.5;   // probability that a parking spot holds a car
  double static_object_rate = 0.2;  // probability that a furniture spot holds an object
  InteractionPlan interaction;      // off by default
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

// The pair of the interaction mode (-1 when none was found).
struct InteractionPair {
  int agent_a = -1;       // indices into SimulationResult::agents; agent_a was created first
  int agent_b = -1;
  int zone = -1;          // index into RoadLayout::zones
  int select_step = -1;   // step at which the pair was picked
};

struct SimulationResult {
  std::vector<AgentRecord> agents;
  std::vector<Interaction> interactions;
  InteractionPair pair;   // interaction mode only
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

  // Interaction mode (interaction_plan.cpp).
  bool plan_interaction_pair();
  void spawn_interaction_pair();
  void free_drive_step(Agent& agent);
  bool predict_free_drive(Agent agent, double entry, int max_steps, std::vector<double>* S);
  bool soft_yield(int agent_index, int other_index, int zone, double z0, double z1, double w0,
                  double w1, double* accel) const;
  bool is_interaction_pair(int a, int b) const {
    return pair_x_ >= 0 && ((a == pair_x_ && b == pair_y_) || (a == pair_y_ && b == pair_x_));
  }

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
  int pair_x_ = -1;       // interaction mode: the pair (agent indices, pair_x_ < pair_y_)
  int pair_y_ = -1;
  int pair_zone_ = -1;
  int pair_step_ = -1;
  std::array<double, 2> pair_point_s_ = {0.0, 0.0};  // conflict point on the zone's two lanes, m
  double pair_cross_sin_ = 1.0;            // |sin| of the angle between the lanes there
  std::vector<Agent> pair_spawn_;          // the prepared pair members, spawned at pair_spawn_step_
  std::array<int, 2> pair_spawn_step_ = {0, 0};
  std::vector<uint8_t> pair_lane_;         // per lane: on a pair member's approach (kept free)
  int step_ = 0;          // current step; negative during warm-up, 0..109 recorded
  double time_s_ = 0.0;   // seconds since the start of the warm-up
  int warmup_steps_ = 0;
};

}  // namespace jp::synth
