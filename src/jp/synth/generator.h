// The synthetic AV2 scenario generator: a random road layout, a traffic simulation on it, the
// choice of AV, focal and scored agents around a real interaction, and the AV2 scenario and
// map that a tracker on the AV would have produced. Scenario `index` of a given seed is always
// the same, whatever else is generated (each scenario has its own random stream).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "jp/av2/scenario.h"
#include "jp/av2/static_map.h"
#include "jp/core/status.h"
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

  // Names the first bad field.
  Status validate() const;
};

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
};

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
  GeneratorConfig config_;
};

}  // namespace jp::synth
