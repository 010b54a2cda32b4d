// The synthetic AV2 scenario generator: a random road layout, a traffic simulation on it, the
// choice of AV, focal and scored agents around a real interaction, and the AV2 scenario and
// map that a tracker on the AV would have produced. Scenario `index` of a given seed is always
// the same, whatever else is generated (each scenario has its own random stream).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "jp/av2/scenario.h"
#include "jp/av2/static_map.h"
#include "jp/core/status.h"
#include "jp/synth/interaction_label.h"
#include "jp/synth/observation.h"
#include "jp/synth/road_layout.h"
#include "jp/synth/traffic_sim.h"
#include "jp/synth/truth_checks.h"

namespace jp::synth {

// The six AV2 cities.
inline constexpr std::array<std::string_view, 6> kAv2Cities = {
    "austin", "miami", "pittsburgh", "dearborn", "washington-dc", "palo-alto"};

struct GeneratorConfig {
  uint64_t seed = 1;                    // base seed; scenario i draws from its own stream
  std::vector<LayoutKind> layouts = {LayoutKind::kIntersection, LayoutKind::kTJunction,
                                     LayoutKind::kMerge, LayoutKind::kStraight};  // drawn uniformly
  double warmup_s = 7.0;                // simulated before timestep 0
  double min_traffic_level = 0.35;      // per-scenario demand is drawn in [min, max] (0..1)
  double max_traffic_level = 1.0;
  double min_pedestrian_level = 0.2;    // per-scenario pedestrian demand range (0..1)
  double max_pedestrian_level = 1.0;
  int max_attempts = 40;                // simulations tried before generate() gives up (throws)
  ObservationConfig observation;        // tracker model
  PlausibilityLimits limits;            // checks every accepted scenario passes
  // Interaction benchmark (docs/synth.md): every scene is built around two actors whose order
  // of passage at a conflict point is decided only after the observed past, from an outcome
  // bit of its own random stream; the scene carries an InteractionLabel. Layouts: intersection,
  // t_junction.
  bool interaction = false;
  int forced_outcome = -1;              // interaction mode: -1 draws the outcome, 0 / 1 force it

  // Names the first bad field.
  Status validate() const;
};

// Presets of `jointpred synth --preset`: "default" (every layout, the generator as it always
// was) and "interaction" (the interaction benchmark over the layouts that support it).
inline constexpr std::array<std::string_view, 2> kGeneratorPresets = {"default", "interaction"};
// The configuration of a preset with the given seed; an error names the unknown preset.
Expected<GeneratorConfig> preset_config(std::string_view preset, uint64_t seed);
// Layouts with interaction scenes (junction crossings).
bool supports_interaction(LayoutKind kind);

// The interaction that made the focal track focal (agent indices into GeneratedScenario::truth).
struct FocalInteraction {
  InteractionKind kind = InteractionKind::kConflict;
  int partner = -1;
  int step_begin = 0;
  int step_end = 0;
};

struct GeneratedScenario {
  av2::Scenario scenario;          // noisy tracks with categories, all 110 steps (train/val form)
  av2::StaticMap map;              // the local map, city frame
  LayoutKind layout = LayoutKind::kStraight;
  JunctionControl control = JunctionControl::kNone;
  std::vector<AgentRecord> truth;  // noise-free simulated states, city frame, one per agent
  std::vector<int> track_agent;    // per scenario track: index into truth
  std::vector<Interaction> interactions;  // agent indices into truth
  FocalInteraction focal_interaction;
  int av_agent = -1;               // index into truth
  int focal_agent = -1;            // index into truth
  double max_speed_limit_mps = 0.0;  // highest speed limit of the layout
  int attempts = 1;                // simulations run until one passed every check
  // Interaction mode: the label (written as interaction_<id>.json for train and val) and the
  // truth indices of its two actors.
  std::optional<InteractionLabel> interaction;
  std::array<int, 2> interaction_agents = {-1, -1};
};

// What measure_interactions() found over scenes 0..n-1 of an interaction configuration, each
// generated with the outcome forced to 0 and to 1 (A = actors[0], B = actors[1]).
struct InteractionMeasurement {
  int scenes = 0;
  std::array<int, 2> kinds = {0, 0};        // junction_order, merge_order
  std::array<int, 2> drawn_outcomes = {0, 0};
  int same_past = 0;           // tracks identical at timesteps 0..49 for both outcomes
  int actors_scored = 0;       // both actors focal or scored (fully observed) in both outcomes
  int both_plausible = 0;      // both outcomes pass the plausibility checks, order as labelled
  int genuine = 0;             // all three of the above
  int cross_collisions = 0;    // A's future where A goes first with B's where B goes first
  int yield_collisions = 0;    // A's future where B goes first with B's where A goes first
  int same_collisions = 0;     // A and B from the same outcome (either one)
  double mean_pass_gap_steps = 0.0;  // pass_steps difference, averaged over both outcomes
};
// First timestep (0..109) at which the (city-frame) truth centre is within kPassRadiusM of
// (x, y); -1 if never.
int interaction_pass_step(const AgentRecord& truth, double x, double y);
// The outcome bit of scene `index` when it is not forced (its own random stream).
int interaction_outcome_bit(uint64_t seed, int64_t index);

InteractionMeasurement measure_interactions(const GeneratorConfig& config, int64_t num_scenes);

// UUID-shaped (version-4 style, lowercase 8-4-4-4-12) id derived from seed and index.
std::string scenario_uuid(uint64_t seed, int64_t index);

// Removes timesteps >= 50 as in the AV2 test split (num_timestamps stays 110); tracks without
// an observed row are dropped.
void strip_future(av2::Scenario& scenario);

class ScenarioGenerator {
 public:
  // Throws jp::ContractError when config.validate() fails.
  explicit ScenarioGenerator(GeneratorConfig config);

  const GeneratorConfig& config() const { return config_; }
  // Deterministic in (config, index); safe to call from several threads at once. Throws
  // std::runtime_error when no attempt of config.max_attempts gives a plausible scenario with
  // an interacting focal agent (not seen in practice: a few percent of attempts fail).
  GeneratedScenario generate(int64_t index) const;

 private:
  GeneratedScenario generate_interaction(int64_t index) const;  // interaction_mode.cpp

  GeneratorConfig config_;
};

}  // namespace jp::synth
