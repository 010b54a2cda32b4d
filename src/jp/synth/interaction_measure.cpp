// measure_interactions(): the figures docs/synth.md reports for the interaction benchmark.
#include <cmath>
#include <map>

#include "jp/synth/generator.h"

namespace jp::synth {

namespace {

constexpr int kT = av2::kNumTimesteps;
constexpr int kPast = av2::kNumObservedSteps;

// Every track with rows before timestep 50 has the same id, type, category and rows in both.
bool same_past(const av2::Scenario& x, const av2::Scenario& y) {
  auto past = [](const av2::Scenario& s) {
    std::map<std::string, std::pair<const av2::Track*, std::vector<av2::ObjectState>>> out;
    for (const av2::Track& track : s.tracks) {
      std::vector<av2::ObjectState> rows;
      for (const av2::ObjectState& state : track.states) {
        if (state.timestep < kPast) rows.push_back(state);
      }
      if (!rows.empty()) out[track.track_id] = {&track, std::move(rows)};
    }
    return out;
  };
  const auto px = past(x);
  const auto py = past(y);
  if (px.size() != py.size() || x.focal_track_id != y.focal_track_id) return false;
  for (const auto& [id, entry] : px) {
    const auto it = py.find(id);
    if (it == py.end()) return false;
    const av2::Track& a = *entry.first;
    const av2::Track& b = *it->second.first;
    if (a.object_type != b.object_type || a.category != b.category) return false;
    if (entry.second.size() != it->second.second.size()) return false;
    for (size_t k = 0; k < entry.second.size(); ++k) {
      const av2::ObjectState& s = entry.second[k];
      const av2::ObjectState& t = it->second.second[k];
      if (s.timestep != t.timestep || s.observed != t.observed || s.x_W != t.x_W || s.y_W != t.y_W ||
          s.heading_W != t.heading_W || s.vx_W != t.vx_W || s.vy_W != t.vy_W) {
        return false;
      }
    }
  }
  return true;
}

bool scored_full(const av2::Scenario& scenario, const std::string& id) {
  for (const av2::Track& track : scenario.tracks) {
    if (track.track_id != id) continue;
    return (track.category == av2::TrackCategory::kFocalTrack ||
            track.category == av2::TrackCategory::kScoredTrack) &&
           track.states.size() == static_cast<size_t>(kT);
  }
  return false;
}

bool plausible(const GeneratedScenario& g, const PlausibilityLimits& limits) {
  std::vector<std::vector<Vec2>> areas;
  for (size_t i = 0; i < g.map.drivable_areas().size(); ++i) {
    std::vector<Vec2> ring;
    for (const av2::Point3& p : g.map.drivable_area_polygon(i)) ring.push_back({p.x, p.y});
    areas.push_back(std::move(ring));
  }
  if (!check_plausibility(g.truth, areas, g.max_speed_limit_mps, limits).ok()) return false;
  const InteractionLabel& label = *g.interaction;
  int steps[2];
  for (int m = 0; m < 2; ++m) {
    steps[m] = interaction_pass_step(g.truth[static_cast<size_t>(g.interaction_agents[static_cast<size_t>(m)])],
                                     label.conflict_point[0], label.conflict_point[1]);
    if (steps[m] < kPast || steps[m] != label.pass_steps[static_cast<size_t>(m)]) return false;
  }
  return steps[label.outcome] < steps[1 - label.outcome];
}

// Footprints of a and b overlap at some future timestep where both are present.
bool collide(const AgentRecord& a, const AgentRecord& b) {
  for (int t = kPast; t < kT; ++t) {
    const TruthState& s = a.states[static_cast<size_t>(t)];
    const TruthState& u = b.states[static_cast<size_t>(t)];
    if (s.present && u.present && footprints_overlap(agent_footprint(a, s, 0.0), agent_footprint(b, u, 0.0))) {
      return true;
    }
  }
  return false;
}

}  // namespace

InteractionMeasurement measure_interactions(const GeneratorConfig& config, int64_t num_scenes) {
  GeneratorConfig forced[2] = {config, config};
  for (int o = 0; o < 2; ++o) {
    forced[o].interaction = true;
    forced[o].forced_outcome = o;
  }
  const ScenarioGenerator generators[2] = {ScenarioGenerator(forced[0]), ScenarioGenerator(forced[1])};
  InteractionMeasurement m;
  double gap_sum = 0.0;
  for (int64_t index = 0; index < num_scenes; ++index) {
    // g[o]: outcome o, i.e. actors[o] passes first.
    const GeneratedScenario g[2] = {generators[0].generate(index), generators[1].generate(index)};
    const InteractionLabel& l0 = *g[0].interaction;
    const InteractionLabel& l1 = *g[1].interaction;
    ++m.scenes;
    ++m.kinds[static_cast<size_t>(l0.kind)];
    ++m.drawn_outcomes[static_cast<size_t>(interaction_outcome_bit(config.seed, index))];
    const bool past = same_past(g[0].scenario, g[1].scenario) && l0.actors == l1.actors;
    const bool scored = scored_full(g[0].scenario, l0.actors[0]) && scored_full(g[0].scenario, l0.actors[1]) &&
                        scored_full(g[1].scenario, l1.actors[0]) && scored_full(g[1].scenario, l1.actors[1]);
    const bool both = plausible(g[0], config.limits) && plausible(g[1], config.limits);
    m.same_past += past ? 1 : 0;
    m.actors_scored += scored ? 1 : 0;
    m.both_plausible += both ? 1 : 0;
    m.genuine += past && scored && both ? 1 : 0;
    auto actor = [&](int o, int member) -> const AgentRecord& {
      return g[o].truth[static_cast<size_t>(g[o].interaction_agents[static_cast<size_t>(member)])];
    };
    m.cross_collisions += collide(actor(0, 0), actor(1, 1)) ? 1 : 0;
    m.yield_collisions += collide(actor(1, 0), actor(0, 1)) ? 1 : 0;
    m.same_collisions += collide(actor(0, 0), actor(0, 1)) || collide(actor(1, 0), actor(1, 1)) ? 1 : 0;
    gap_sum += 0.5 * (std::abs(l0.pass_steps[0] - l0.pass_steps[1]) + std::abs(l1.pass_steps[0] - l1.pass_steps[1]));
  }
  m.mean_pass_gap_steps = m.scenes > 0 ? gap_sum / m.scenes : 0.0;
  return m;
}

}  // namespace jp::synth
