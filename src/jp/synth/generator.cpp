#include "jp/synth/generator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "jp/core/check.h"
#include "jp/core/log.h"
#include "jp/synth/layouts.h"
#include "jp/synth/map_export.h"

namespace jp::synth {

namespace {

using av2::ObjectType;
constexpr int kT = av2::kNumTimesteps;

bool full_track(const AgentRecord& agent) { return agent.first_step == 0 && agent.last_step == kT - 1; }

double path_length(const AgentRecord& agent) {
  double length = 0.0;
  for (int t = 1; t < kT; ++t) {
    const TruthState& a = agent.states[static_cast<size_t>(t - 1)];
    const TruthState& b = agent.states[static_cast<size_t>(t)];
    if (a.present && b.present) length += std::hypot(b.x - a.x, b.y - a.y);
  }
  return length;
}

double type_weight(ObjectType type) {
  switch (type) {
    case ObjectType::kVehicle: return 1.0;
    case ObjectType::kMotorcyclist: return 0.8;
    case ObjectType::kBus: return 0.6;
    case ObjectType::kCyclist: return 0.6;
    case ObjectType::kPedestrian: return 0.3;
    default: return 0.0;
  }
}

double kind_weight(InteractionKind kind) {
  switch (kind) {
    case InteractionKind::kConflict: return 3.0;
    case InteractionKind::kYield: return 3.0;
    case InteractionKind::kPedestrianYield: return 2.5;
    case InteractionKind::kCutIn: return 2.5;
    case InteractionKind::kFollow: return 1.0;
  }
  return 0.0;
}

bool strong_kind(InteractionKind kind) { return kind != InteractionKind::kFollow; }

struct Roles {
  TrackRoles tracks;
  FocalInteraction interaction;
};

// Picks the focal agent around an interaction, an AV that sees it all the time and the scored
// agents near the AV (the focal's interaction partners first).
bool choose_roles(const SimulationResult& sim, LayoutKind kind, double range_m, Rng& rng,
                  Roles* roles) {
  const int n = static_cast<int>(sim.agents.size());
  std::vector<double> score(static_cast<size_t>(n), 0.0);
  std::vector<uint8_t> strong(static_cast<size_t>(n), 0);
  std::vector<int> best_interaction(static_cast<size_t>(n), -1);
  std::vector<double> best_value(static_cast<size_t>(n), 0.0);
  for (int k = 0; k < static_cast<int>(sim.interactions.size()); ++k) {
    const Interaction& it = sim.interactions[static_cast<size_t>(k)];
    if (it.step_end < 10 || it.step_begin > kT - 1) continue;
    double value = kind_weight(it.kind) * (it.step_end >= av2::kNumObservedSteps ? 2.0 : 0.7);
    if (it.step_begin >= 40) value *= 1.3;
    for (int side = 0; side < 2; ++side) {
      const int agent = side == 0 ? it.agent_a : it.agent_b;
      const int partner = side == 0 ? it.agent_b : it.agent_a;
      if (sim.agents[static_cast<size_t>(partner)].is_static) continue;
      const double v = side == 0 ? value : 0.8 * value;
      score[static_cast<size_t>(agent)] += v;
      if (strong_kind(it.kind)) strong[static_cast<size_t>(agent)] = 1;
      if (v > best_value[static_cast<size_t>(agent)]) {
        best_value[static_cast<size_t>(agent)] = v;
        best_interaction[static_cast<size_t>(agent)] = k;
      }
    }
  }
  const bool needs_conflict = kind != LayoutKind::kStraight;
  struct Candidate {
    int agent;
    double weight;
  };
  std::vector<Candidate> focal_candidates;
  std::vector<double> travelled(static_cast<size_t>(n), 0.0);
  for (int i = 0; i < n; ++i) {
    const AgentRecord& agent = sim.agents[static_cast<size_t>(i)];
    if (agent.is_static || !full_track(agent)) continue;
    travelled[static_cast<size_t>(i)] = path_length(agent);
    if (score[static_cast<size_t>(i)] <= 0.0) continue;
    if (needs_conflict && !strong[static_cast<size_t>(i)]) continue;
    const bool moved = travelled[static_cast<size_t>(i)] > 8.0;
    if (!moved && !strong[static_cast<size_t>(i)]) continue;
    const double w = score[static_cast<size_t>(i)] * type_weight(agent.object_type) * (moved ? 1.0 : 0.3);
    if (w > 0.0) focal_candidates.push_back({i, w});
  }
  std::sort(focal_candidates.begin(), focal_candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.weight > b.weight; });
  if (focal_candidates.size() > 6) focal_candidates.resize(6);
  while (!focal_candidates.empty()) {
    std::vector<double> weights;
    for (const Candidate& c : focal_candidates) weights.push_back(c.weight);
    const size_t pick = rng.weighted_index(weights);
    const int focal = focal_candidates[pick].agent;
    focal_candidates.erase(focal_candidates.begin() + static_cast<std::ptrdiff_t>(pick));
    // The AV: a car present throughout that keeps the focal agent well inside sensor range.
    std::vector<Candidate> av_candidates;
    const AgentRecord& f = sim.agents[static_cast<size_t>(focal)];
    for (int i = 0; i < n; ++i) {
      if (i == focal) continue;
      const AgentRecord& agent = sim.agents[static_cast<size_t>(i)];
      if (agent.is_static || agent.object_type != ObjectType::kVehicle ||
          agent.agent_class != AgentClass::kCar || !full_track(agent)) {
        continue;
      }
      double max_d = 0.0;
      for (int t = 0; t < kT; ++t) {
        const TruthState& a = agent.states[static_cast<size_t>(t)];
        const TruthState& b = f.states[static_cast<size_t>(t)];
        max_d = std::max(max_d, std::hypot(a.x - b.x, a.y - b.y));
      }
      if (max_d > 0.75 * range_m) continue;
      const TruthState& a49 = agent.states[av2::kCurrentStep];
      const TruthState& f49 = f.states[av2::kCurrentStep];
      const double d49 = std::hypot(a49.x - f49.x, a49.y - f49.y);
      const double w = (1.0 / (1.0 + d49 / 15.0)) * (travelled[static_cast<size_t>(i)] > 8.0 ? 1.0 : 0.3);
      av_candidates.push_back({i, w});
    }
    if (av_candidates.empty()) continue;
    std::vector<double> weights_av;
    for (const Candidate& c : av_candidates) weights_av.push_back(c.weight);
    const int av = av_candidates[rng.weighted_index(weights_av)].agent;

    roles->tracks = TrackRoles{};
    roles->tracks.av = av;
    roles->tracks.focal = focal;
    const int k = best_interaction[static_cast<size_t>(focal)];
    const Interaction& it = sim.interactions[static_cast<size_t>(k)];
    roles->interaction.kind = it.kind;
    roles->interaction.partner = it.agent_a == focal ? it.agent_b : it.agent_a;
    roles->interaction.step_begin = it.step_begin;
    roles->interaction.step_end = it.step_end;
    // Scored: fully visible dynamic agents; the focal's partners always, others near the AV.
    auto fully_visible = [&](int i) {
      const AgentRecord& agent = sim.agents[static_cast<size_t>(i)];
      if (!full_track(agent)) return false;
      for (int t = 0; t < kT; ++t) {
        if (!visible_from_av(sim, av, i, t, range_m)) return false;
      }
      return true;
    };
    std::vector<uint8_t> chosen(static_cast<size_t>(n), 0);
    chosen[static_cast<size_t>(av)] = 1;
    chosen[static_cast<size_t>(focal)] = 1;
    const int max_scored = rng.uniform_int(3, 10);
    for (const Interaction& other : sim.interactions) {
      if (other.agent_a != focal && other.agent_b != focal) continue;
      const int partner = other.agent_a == focal ? other.agent_b : other.agent_a;
      if (chosen[static_cast<size_t>(partner)] || sim.agents[static_cast<size_t>(partner)].is_static) continue;
      if (static_cast<int>(roles->tracks.scored.size()) >= max_scored || !fully_visible(partner)) continue;
      chosen[static_cast<size_t>(partner)] = 1;
      roles->tracks.scored.push_back(partner);
    }
    const TruthState& av49 = sim.agents[static_cast<size_t>(av)].states[av2::kCurrentStep];
    for (int i = 0; i < n && static_cast<int>(roles->tracks.scored.size()) < max_scored; ++i) {
      if (chosen[static_cast<size_t>(i)]) continue;
      const AgentRecord& agent = sim.agents[static_cast<size_t>(i)];
      if (!full_track(agent)) continue;
      const TruthState& s49 = agent.states[av2::kCurrentStep];
      if (std::hypot(s49.x - av49.x, s49.y - av49.y) > 30.0) continue;
      const double p = agent.is_static ? 0.05 : 0.75;
      if (!rng.bernoulli(p) || !fully_visible(i)) continue;
      chosen[static_cast<size_t>(i)] = 1;
      roles->tracks.scored.push_back(i);
    }
    return true;
  }
  return false;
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

}  // namespace

Status GeneratorConfig::validate() const {
  if (layouts.empty()) return Status::error("generator.layouts must name at least one layout");
  if (!(warmup_s >= 0.0 && warmup_s <= 60.0)) return Status::error("generator.warmup_s must be in [0, 60]");
  if (!(min_traffic_level >= 0.0 && min_traffic_level <= max_traffic_level && max_traffic_level <= 1.0)) {
    return Status::error("generator.min/max_traffic_level must satisfy 0 <= min <= max <= 1");
  }
  if (!(min_pedestrian_level >= 0.0 && min_pedestrian_level <= max_pedestrian_level &&
        max_pedestrian_level <= 1.0)) {
    return Status::error("generator.min/max_pedestrian_level must satisfy 0 <= min <= max <= 1");
  }
  if (max_attempts < 1) return Status::error("generator.max_attempts must be >= 1");
  if (forced_outcome < -1 || forced_outcome > 1) {
    return Status::error("generator.forced_outcome must be -1 (draw), 0 or 1");
  }
  if (interaction) {
    std::string unsupported;
    for (LayoutKind kind : layouts) {
      if (supports_interaction(kind)) continue;
      const std::string name(to_string(kind));
      if (unsupported.find(name) == std::string::npos) unsupported += (unsupported.empty() ? "" : ", ") + name;
    }
    if (!unsupported.empty()) {
      return Status::error("generator.layouts: " + unsupported +
                           ": no interaction scenes (interaction preset: intersection, t_junction)");
    }
  }
  if (Status status = observation.validate(); !status) return status;
  if (!(limits.max_accel_mps2 > 0.0 && limits.max_yaw_rate_rps > 0.0 && limits.speed_margin >= 1.0)) {
    return Status::error("generator.limits must be positive (speed_margin >= 1)");
  }
  return Status::ok();
}

std::string scenario_uuid(uint64_t seed, int64_t index) {
  const uint64_t base = hash_combine(hash_combine(0x5eed5eedULL, seed), static_cast<uint64_t>(index));
  uint64_t hi = mix64(base);
  uint64_t lo = mix64(base ^ 0xa5a5a5a5a5a5a5a5ULL);
  hi = (hi & ~uint64_t{0xf000}) | uint64_t{0x4000};                  // version 4
  lo = (lo & ~(uint64_t{0xc} << 60)) | (uint64_t{0x8} << 60);         // variant 10xx
  char text[40];
  std::snprintf(text, sizeof(text), "%08x-%04x-%04x-%04x-%012llx",
                static_cast<unsigned>(hi >> 32), static_cast<unsigned>((hi >> 16) & 0xffff),
                static_cast<unsigned>(hi & 0xffff), static_cast<unsigned>(lo >> 48),
                static_cast<unsigned long long>(lo & 0xffffffffffffULL));
  return text;
}

void strip_future(av2::Scenario& scenario) {
  std::vector<av2::Track> kept;
  int64_t rows = 0;
  for (av2::Track& track : scenario.tracks) {
    std::erase_if(track.states, [](const av2::ObjectState& s) { return s.timestep >= av2::kNumObservedSteps; });
    if (track.states.empty()) continue;
    rows += static_cast<int64_t>(track.states.size());
    kept.push_back(std::move(track));
  }
  scenario.tracks = std::move(kept);
  scenario.num_rows = rows;
}

ScenarioGenerator::ScenarioGenerator(GeneratorConfig config) : config_(std::move(config)) {
  const Status status = config_.validate();
  JP_CHECK(status.is_ok(), status.is_ok() ? std::string() : status.message());
}

bool supports_interaction(LayoutKind kind) {
  return kind == LayoutKind::kIntersection || kind == LayoutKind::kTJunction;
}

Expected<GeneratorConfig> preset_config(std::string_view preset, uint64_t seed) {
  GeneratorConfig config;
  config.seed = seed;
  if (preset == "default") return config;
  if (preset == "interaction") {
    config.interaction = true;
    config.layouts = {LayoutKind::kIntersection, LayoutKind::kTJunction};
    // Attempts whose layout has no usable conflict zone (all-way stop, lights) cost no
    // simulation; about half of the simulated ones are kept.
    config.max_attempts = 60;
    return config;
  }
  return Error{"--preset: unknown preset '" + std::string(preset) + "' (valid: default, interaction)"};
}

GeneratedScenario ScenarioGenerator::generate(int64_t index) const {
  if (config_.interaction) return generate_interaction(index);
  const GeneratorConfig& cfg = config_;
  GeneratedScenario out;
  out.scenario.scenario_id = scenario_uuid(cfg.seed, index);
  const uint64_t scenario_seed = hash_combine(hash_combine(cfg.seed, static_cast<uint64_t>(index)), 0x51a7ULL);
  // The layout kind is drawn once per scenario, before any attempt: redrawing it per attempt
  // would shift the mix toward the kinds whose simulations succeed most often.
  Rng kind_rng(hash_combine(scenario_seed, 0x1a40c7ULL));
  const LayoutKind kind =
      cfg.layouts[static_cast<size_t>(kind_rng.uniform_int(0, static_cast<int>(cfg.layouts.size()) - 1))];
  // Every accepted scenario passed the plausibility checks and has an interacting focal agent;
  // a failed attempt resimulates with a fresh layout of the same kind.
  for (int attempt = 0; attempt < cfg.max_attempts; ++attempt) {
    Rng rng(hash_combine(scenario_seed, static_cast<uint64_t>(attempt)));
    RoadLayout layout = build_layout(kind, rng);
    SimConfig sim_config;
    sim_config.warmup_s = cfg.warmup_s;
    sim_config.traffic_level = rng.uniform(cfg.min_traffic_level, cfg.max_traffic_level);
    sim_config.pedestrian_level = rng.uniform(cfg.min_pedestrian_level, cfg.max_pedestrian_level);
    sim_config.parking_occupancy = rng.uniform(0.2, 0.8);
    sim_config.static_object_rate = rng.uniform(0.1, 0.35);
    TrafficSimulator simulator(layout, sim_config, rng.fork(1));
    SimulationResult sim = simulator.run();
    Roles roles;
    Rng role_rng = rng.fork(2);
    if (!choose_roles(sim, kind, cfg.observation.sensor_range_m, role_rng, &roles)) {
      log::debug("synth scenario {} ({}) attempt {}: no interacting focal agent", index,
                 to_string(kind), attempt);
      continue;
    }
    const PlausibilityReport report =
        check_plausibility(sim.agents, layout.drivable_areas_L, layout.max_speed_limit, cfg.limits);
    if (!report.ok()) {
      log::debug("synth scenario {} ({}) attempt {}: {}", index, to_string(kind), attempt,
                 report.first_problem);
      continue;
    }
    Rng obs_rng = rng.fork(3);
    ObservedTracks observed = observe(sim, roles.tracks, layout.city, cfg.observation, obs_rng);

    av2::Scenario& scenario = out.scenario;
    scenario.city = std::string(kAv2Cities[static_cast<size_t>(rng.uniform_int(0, 5))]);
    scenario.focal_track_id = observed.focal_track_id;
    const int64_t start = int64_t{315900000000000000} +
                          static_cast<int64_t>(rng.next_u64() % uint64_t{150000000000}) * 1000;
    scenario.start_timestamp_ns = static_cast<double>(start);
    scenario.end_timestamp_ns =
        static_cast<double>(start + int64_t{100000000} * (av2::kNumTimesteps - 1));
    scenario.num_timestamps = av2::kNumTimesteps;
    scenario.tracks = std::move(observed.tracks);
    scenario.num_rows = 0;
    for (const av2::Track& track : scenario.tracks) scenario.num_rows += static_cast<int64_t>(track.states.size());

    out.map = to_static_map(layout);
    out.layout = kind;
    out.control = layout.control;
    out.truth.reserve(sim.agents.size());
    for (const AgentRecord& record : sim.agents) out.truth.push_back(to_city(record, layout.city));
    out.track_agent = std::move(observed.track_agent);
    out.interactions = std::move(sim.interactions);
    out.focal_interaction = roles.interaction;
    out.av_agent = roles.tracks.av;
    out.focal_agent = roles.tracks.focal;
    out.max_speed_limit_mps = layout.max_speed_limit;
    out.attempts = attempt + 1;
    return out;
  }
  throw std::runtime_error("synthetic scenario " + std::to_string(index) +
                           ": no plausible simulation with an interacting focal agent in " +
                           std::to_string(cfg.max_attempts) + " attempts");
}

}  // namespace jp::synth
