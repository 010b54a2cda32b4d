// The generator's interaction mode (the interaction benchmark, docs/synth.md).
//
// Per attempt, the layout and the traffic are drawn exactly once and simulated twice with the
// traffic simulator's interaction mode (traffic_sim.h, InteractionPlan): once with the pair's
// first-created member passing the conflict point first, once with the other. The two runs are
// the same computation up to timestep 49 (the order is only consulted from timestep 50 on), and
// the attempt is kept only when both runs pass every check: plausibility, both actors fully
// observed scored tracks passing the conflict point after the observed past in the planned
// order, and identical observed tracks at timesteps 0..49. Whether an attempt is kept therefore
// does not depend on the outcome, and the outcome (its own random stream, or forced) only
// selects which of the two runs is returned: forcing the other outcome gives the same past.
#include <algorithm>
#include <bit>
#include <cmath>
#include <map>
#include <stdexcept>

#include "jp/core/log.h"
#include "jp/synth/generator.h"
#include "jp/synth/layouts.h"
#include "jp/synth/map_export.h"

namespace jp::synth {

namespace {

using av2::ObjectType;
constexpr int kT = av2::kNumTimesteps;
constexpr int kPast = av2::kNumObservedSteps;

bool full_track(const AgentRecord& agent) { return agent.first_step == 0 && agent.last_step == kT - 1; }

double type_weight(ObjectType type) {
  switch (type) {
    case ObjectType::kVehicle: return 1.0;
    case ObjectType::kMotorcyclist: return 0.8;
    case ObjectType::kBus: return 0.6;
    case ObjectType::kCyclist: return 0.6;
    default: return 0.3;
  }
}

AgentRecord to_city(const AgentRecord& record, const CityTransform& city) {
  AgentRecord out = record;
  for (TruthState& s : out.states) {
    if (!s.present) continue;
    const Vec2 p = city.point_to_city({s.x, s.y});
    const Vec2 v = city.vector_to_city({s.vx, s.vy});
    s.x = p.x;
    s.y = p.y;
    s.vx = v.x;
    s.vy = v.y;
    s.heading = city.heading_to_city(s.heading);
  }
  return out;
}

// Where the two centre lines of a zone cross (closest samples of the two core spans) or join
// (merge: the lanes' common end), layout frame.
Vec2 conflict_point_L(const RoadLayout& layout, const ConflictZone& zone) {
  const SimLane& a = layout.lanes[static_cast<size_t>(zone.lane[0])];
  const SimLane& b = layout.lanes[static_cast<size_t>(zone.lane[1])];
  if (zone.kind == ZoneKind::kMerge) return 0.5 * (a.center_L.back() + b.center_L.back());
  auto span = [](const SimLane& lane, double s0, double s1) {
    const int last = static_cast<int>(lane.center_L.size()) - 1;
    return std::pair{std::clamp(static_cast<int>(std::floor(s0 / lane.ds)), 0, last),
                     std::clamp(static_cast<int>(std::ceil(s1 / lane.ds)), 0, last)};
  };
  const auto [a0, a1] = span(a, zone.begin[0], zone.end[0]);
  const auto [b0, b1] = span(b, zone.begin[1], zone.end[1]);
  double best = std::numeric_limits<double>::infinity();
  Vec2 point = a.center_L[static_cast<size_t>(a0)];
  for (int i = a0; i <= a1; ++i) {
    for (int j = b0; j <= b1; ++j) {
      const Vec2 p = a.center_L[static_cast<size_t>(i)];
      const Vec2 q = b.center_L[static_cast<size_t>(j)];
      const double d = squared_norm(p - q);
      if (d < best) {
        best = d;
        point = 0.5 * (p + q);
      }
    }
  }
  return point;
}

struct InteractionRoles {
  TrackRoles tracks;
  int focal = -1;
  int partner = -1;
};

bool fully_visible(const SimulationResult& sim, int av, int agent, double range_m) {
  if (!full_track(sim.agents[static_cast<size_t>(agent)])) return false;
  for (int t = 0; t < kT; ++t) {
    if (!visible_from_av(sim, av, agent, t, range_m)) return false;
  }
  return true;
}

bool same_states(const AgentRecord& a, const AgentRecord& b) {
  for (int t = 0; t < kT; ++t) {
    const TruthState& x = a.states[static_cast<size_t>(t)];
    const TruthState& y = b.states[static_cast<size_t>(t)];
    if (x.present != y.present || x.x != y.x || x.y != y.y || x.heading != y.heading) return false;
  }
  return true;
}

// Focal: one of the pair (vehicles preferred), the other scored; an AV that keeps both in range
// in both runs (one whose own motion does not depend on the outcome preferred); other scored
// agents fully visible in both runs. Every random choice is made on conditions over both runs.
bool choose_interaction_roles(const std::array<SimulationResult, 2>& sims, const InteractionPair& pair,
                              double range_m, Rng& rng, InteractionRoles* roles) {
  const SimulationResult& s0 = sims[0];
  const SimulationResult& s1 = sims[1];
  const int a = pair.agent_a;
  const int b = pair.agent_b;
  const double weights[2] = {type_weight(s0.agents[static_cast<size_t>(a)].object_type),
                             type_weight(s0.agents[static_cast<size_t>(b)].object_type)};
  const int focal = rng.weighted_index(weights) == 0 ? a : b;
  const int partner = focal == a ? b : a;
  // Agents present at step 0 have the same index in both runs.
  const int n = static_cast<int>(std::min(s0.agents.size(), s1.agents.size()));
  struct Candidate {
    int agent;
    double weight;
  };
  std::vector<Candidate> avs;
  for (int i = 0; i < n; ++i) {
    if (i == a || i == b) continue;
    const AgentRecord& agent = s0.agents[static_cast<size_t>(i)];
    if (agent.is_static || agent.object_type != ObjectType::kVehicle ||
        agent.agent_class != AgentClass::kCar || !full_track(agent) ||
        !full_track(s1.agents[static_cast<size_t>(i)])) {
      continue;
    }
    bool ok = true;
    for (const SimulationResult* sim : {&s0, &s1}) {
      const AgentRecord& av = sim->agents[static_cast<size_t>(i)];
      const AgentRecord& f = sim->agents[static_cast<size_t>(focal)];
      for (int t = 0; t < kT && ok; ++t) {
        const TruthState& p = av.states[static_cast<size_t>(t)];
        const TruthState& q = f.states[static_cast<size_t>(t)];
        ok = std::hypot(p.x - q.x, p.y - q.y) <= 0.75 * range_m;
      }
      ok = ok && fully_visible(*sim, i, a, range_m) && fully_visible(*sim, i, b, range_m);
      if (!ok) break;
    }
    if (!ok) continue;
    const TruthState& p49 = agent.states[av2::kCurrentStep];
    const TruthState& f49 = s0.agents[static_cast<size_t>(focal)].states[av2::kCurrentStep];
    const double d49 = std::hypot(p49.x - f49.x, p49.y - f49.y);
    const bool unaffected = same_states(agent, s1.agents[static_cast<size_t>(i)]);
    avs.push_back({i, (1.0 / (1.0 + d49 / 15.0)) * (unaffected ? 4.0 : 1.0)});
  }
  if (avs.empty()) return false;
  std::vector<double> av_weights;
  for (const Candidate& c : avs) av_weights.push_back(c.weight);
  const int av = avs[rng.weighted_index(av_weights)].agent;

  roles->tracks = TrackRoles{};
  roles->tracks.av = av;
  roles->tracks.focal = focal;
  roles->tracks.scored.push_back(partner);
  roles->focal = focal;
  roles->partner = partner;
  const int max_scored = rng.uniform_int(3, 10);
  const TruthState& av49 = s0.agents[static_cast<size_t>(av)].states[av2::kCurrentStep];
  for (int i = 0; i < n && static_cast<int>(roles->tracks.scored.size()) < max_scored; ++i) {
    if (i == av || i == a || i == b) continue;
    const AgentRecord& agent = s0.agents[static_cast<size_t>(i)];
    if (!full_track(agent) || !full_track(s1.agents[static_cast<size_t>(i)])) continue;
    const TruthState& s49 = agent.states[av2::kCurrentStep];
    if (std::hypot(s49.x - av49.x, s49.y - av49.y) > 30.0) continue;
    const double p = agent.is_static ? 0.05 : 0.75;
    if (!rng.bernoulli(p)) continue;
    if (!fully_visible(s0, av, i, range_m) || !fully_visible(s1, av, i, range_m)) continue;
    roles->tracks.scored.push_back(i);
  }
  return true;
}

bool same_bits(double a, double b) { return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b); }

// Tracks with rows before timestep 50: the same ids, types, categories and rows in both.
bool same_observed_past(const ObservedTracks& x, const ObservedTracks& y, std::string* why) {
  if (x.focal_track_id != y.focal_track_id) {
    *why = "focal track id";
    return false;
  }
  auto past = [](const ObservedTracks& o) {
    std::map<std::string, const av2::Track*> tracks;
    for (const av2::Track& track : o.tracks) {
      if (!track.states.empty() && track.states.front().timestep < kPast) tracks[track.track_id] = &track;
    }
    return tracks;
  };
  const auto px = past(x);
  const auto py = past(y);
  if (px.size() != py.size()) {
    *why = "number of tracks in the past";
    return false;
  }
  for (const auto& [id, tx] : px) {
    const auto it = py.find(id);
    if (it == py.end()) {
      *why = "track " + id + " missing";
      return false;
    }
    const av2::Track& ty = *it->second;
    if (tx->object_type != ty.object_type || tx->category != ty.category) {
      *why = "track " + id + " type or category";
      return false;
    }
    for (size_t k = 0;; ++k) {
      const bool in_x = k < tx->states.size() && tx->states[k].timestep < kPast;
      const bool in_y = k < ty.states.size() && ty.states[k].timestep < kPast;
      if (in_x != in_y) {
        *why = "track " + id + " rows";
        return false;
      }
      if (!in_x) break;
      const av2::ObjectState& a = tx->states[k];
      const av2::ObjectState& b = ty.states[k];
      if (a.timestep != b.timestep || a.observed != b.observed || !same_bits(a.x_W, b.x_W) ||
          !same_bits(a.y_W, b.y_W) || !same_bits(a.heading_W, b.heading_W) ||
          !same_bits(a.vx_W, b.vx_W) || !same_bits(a.vy_W, b.vy_W)) {
        *why = "track " + id + " state at timestep " + std::to_string(a.timestep);
        return false;
      }
    }
  }
  return true;
}

double round_mm(double value) { return std::round(value * 1000.0) / 1000.0; }

}  // namespace

int interaction_pass_step(const AgentRecord& truth, double x, double y) {
  for (int t = 0; t < kT; ++t) {
    const TruthState& s = truth.states[static_cast<size_t>(t)];
    if (s.present && std::hypot(s.x - x, s.y - y) <= kPassRadiusM) return t;
  }
  return -1;
}

int interaction_outcome_bit(uint64_t seed, int64_t index) {
  Rng rng(hash_combine(hash_combine(hash_combine(seed, static_cast<uint64_t>(index)), 0x0c7c0e5eULL), 1));
  return rng.bernoulli(0.5) ? 1 : 0;
}

GeneratedScenario ScenarioGenerator::generate_interaction(int64_t index) const {
  const GeneratorConfig& cfg = config_;
  GeneratedScenario out;
  out.scenario.scenario_id = scenario_uuid(cfg.seed, index);
  const uint64_t scenario_seed = hash_combine(hash_combine(cfg.seed, static_cast<uint64_t>(index)), 0x51a7ULL);
  Rng kind_rng(hash_combine(scenario_seed, 0x1a40c7ULL));
  const LayoutKind kind =
      cfg.layouts[static_cast<size_t>(kind_rng.uniform_int(0, static_cast<int>(cfg.layouts.size()) - 1))];
  const int outcome = cfg.forced_outcome >= 0 ? cfg.forced_outcome : interaction_outcome_bit(cfg.seed, index);
  for (int attempt = 0; attempt < cfg.max_attempts; ++attempt) {
    auto reject = [&](const std::string& why) {
      log::debug("synth interaction scenario {} ({}) attempt {}: {}", index, to_string(kind), attempt, why);
    };
    Rng rng(hash_combine(scenario_seed, static_cast<uint64_t>(attempt)));
    RoadLayout layout = build_layout(kind, rng);
    SimConfig sim_config;
    sim_config.warmup_s = cfg.warmup_s;
    sim_config.traffic_level = rng.uniform(cfg.min_traffic_level, cfg.max_traffic_level);
    sim_config.pedestrian_level = rng.uniform(cfg.min_pedestrian_level, cfg.max_pedestrian_level);
    sim_config.parking_occupancy = rng.uniform(0.2, 0.8);
    sim_config.static_object_rate = rng.uniform(0.1, 0.35);
    sim_config.interaction.enabled = true;
    // sims[0]: pair.agent_a passes first; sims[1]: pair.agent_b.
    std::array<SimulationResult, 2> sims;
    sim_config.interaction.stop_without_pair = true;  // a run without a pair is discarded
    for (int o = 0; o < 2; ++o) {
      SimConfig config = sim_config;
      config.interaction.lower_index_first = o == 0;
      TrafficSimulator simulator(layout, config, rng.fork(1));
      sims[static_cast<size_t>(o)] = simulator.run();
      if (sims[0].pair.agent_a < 0) break;
    }
    const InteractionPair pair = sims[0].pair;
    const InteractionPair& pair1 = sims[1].pair;
    if (pair.agent_a < 0) {
      reject("no conflict zone where a pair can be placed");
      continue;
    }
    JP_CHECK(pair1.agent_a == pair.agent_a && pair1.agent_b == pair.agent_b && pair1.zone == pair.zone &&
                 pair1.select_step == pair.select_step,
             "interaction pair differs between the two runs");
    bool plausible = true;
    for (const SimulationResult& sim : sims) {
      const PlausibilityReport report =
          check_plausibility(sim.agents, layout.drivable_areas_L, layout.max_speed_limit, cfg.limits);
      if (!report.ok()) {
        reject(report.first_problem);
        plausible = false;
        break;
      }
    }
    if (!plausible) continue;
    const ConflictZone& zone = layout.zones[static_cast<size_t>(pair.zone)];
    const Vec2 point_W = layout.city.point_to_city(conflict_point_L(layout, zone));
    const double px = round_mm(point_W.x);
    const double py = round_mm(point_W.y);
    // pass[o][m]: pass step of member m (0: agent_a, 1: agent_b) in run o.
    std::array<std::array<int, 2>, 2> pass{};
    std::array<std::vector<AgentRecord>, 2> truth;
    bool ordered = true;
    for (int o = 0; o < 2 && ordered; ++o) {
      const SimulationResult& sim = sims[static_cast<size_t>(o)];
      truth[static_cast<size_t>(o)].reserve(sim.agents.size());
      for (const AgentRecord& record : sim.agents) truth[static_cast<size_t>(o)].push_back(to_city(record, layout.city));
      for (int m = 0; m < 2; ++m) {
        const int agent = m == 0 ? pair.agent_a : pair.agent_b;
        const AgentRecord& record = truth[static_cast<size_t>(o)][static_cast<size_t>(agent)];
        pass[static_cast<size_t>(o)][static_cast<size_t>(m)] = interaction_pass_step(record, px, py);
        if (!full_track(record)) ordered = false;
      }
      const int first = pass[static_cast<size_t>(o)][static_cast<size_t>(o)];
      const int second = pass[static_cast<size_t>(o)][static_cast<size_t>(1 - o)];
      if (first < kPast || second < kPast || !(first < second)) ordered = false;
    }
    if (!ordered) {
      reject("the pair does not pass the conflict point in the planned order after the past (pass steps " +
             std::to_string(pass[0][0]) + "/" + std::to_string(pass[0][1]) + ", " + std::to_string(pass[1][0]) +
             "/" + std::to_string(pass[1][1]) + ")");
      continue;
    }
    InteractionRoles roles;
    Rng role_rng = rng.fork(2);
    if (!choose_interaction_roles(sims, pair, cfg.observation.sensor_range_m, role_rng, &roles)) {
      reject("no AV that sees both actors throughout");
      continue;
    }
    std::array<ObservedTracks, 2> observed;
    for (int o = 0; o < 2; ++o) {
      Rng obs_rng = rng.fork(3);
      observed[static_cast<size_t>(o)] =
          observe(sims[static_cast<size_t>(o)], roles.tracks, layout.city, cfg.observation, obs_rng, true);
    }
    std::string why;
    if (!same_observed_past(observed[0], observed[1], &why)) {
      reject("observed past differs between the outcomes (" + why + ")");
      continue;
    }
    // actors = {focal, partner}; outcome o means actors[o] passes first.
    const std::array<int, 2> actors = {roles.focal, roles.partner};
    const int sel = actors[static_cast<size_t>(outcome)] == pair.agent_a ? 0 : 1;
    SimulationResult& sim = sims[static_cast<size_t>(sel)];
    ObservedTracks& obs = observed[static_cast<size_t>(sel)];

    InteractionLabel label;
    label.scenario_id = out.scenario.scenario_id;
    label.kind = zone.kind == ZoneKind::kMerge ? InteractionLabelKind::kMergeOrder
                                               : InteractionLabelKind::kJunctionOrder;
    for (int m = 0; m < 2; ++m) {
      const int agent = actors[static_cast<size_t>(m)];
      for (size_t k = 0; k < obs.tracks.size(); ++k) {
        if (obs.track_agent[k] == agent) label.actors[static_cast<size_t>(m)] = obs.tracks[k].track_id;
      }
      label.pass_steps[static_cast<size_t>(m)] =
          pass[static_cast<size_t>(sel)][static_cast<size_t>(agent == pair.agent_a ? 0 : 1)];
    }
    label.conflict_point = {px, py};
    label.outcome = outcome;
    if (Status status = label.validate(); !status) {
      reject("label: " + status.message());
      continue;
    }

    av2::Scenario& scenario = out.scenario;
    scenario.city = std::string(kAv2Cities[static_cast<size_t>(rng.uniform_int(0, 5))]);
    scenario.focal_track_id = obs.focal_track_id;
    const int64_t start = int64_t{315900000000000000} +
                          static_cast<int64_t>(rng.next_u64() % uint64_t{150000000000}) * 1000;
    scenario.start_timestamp_ns = static_cast<double>(start);
    scenario.end_timestamp_ns = static_cast<double>(start + int64_t{100000000} * (av2::kNumTimesteps - 1));
    scenario.num_timestamps = av2::kNumTimesteps;
    scenario.tracks = std::move(obs.tracks);
    scenario.num_rows = 0;
    for (const av2::Track& track : scenario.tracks) scenario.num_rows += static_cast<int64_t>(track.states.size());

    out.map = to_static_map(layout);
    out.layout = kind;
    out.control = layout.control;
    out.truth = std::move(truth[static_cast<size_t>(sel)]);
    out.track_agent = std::move(obs.track_agent);
    out.interactions = std::move(sim.interactions);
    out.focal_interaction.kind = InteractionKind::kConflict;
    out.focal_interaction.partner = roles.partner;
    out.focal_interaction.step_begin = pair.select_step;
    out.focal_interaction.step_end = std::max(label.pass_steps[0], label.pass_steps[1]);
    out.av_agent = roles.tracks.av;
    out.focal_agent = roles.tracks.focal;
    out.max_speed_limit_mps = layout.max_speed_limit;
    out.attempts = attempt + 1;
    out.interaction = std::move(label);
    out.interaction_agents = actors;
    return out;
  }
  throw std::runtime_error("synthetic interaction scenario " + std::to_string(index) +
                           ": no attempt of " + std::to_string(cfg.max_attempts) +
                           " gave a pair passing in either order after the observed past");
}

}  // namespace jp::synth
