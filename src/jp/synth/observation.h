// From noise-free simulated ground truth to AV2 tracks as a tracker on the AV would report
// them: visibility within sensor range, track fragments (late starts, early ends, identity
// switches), track categories, numeric track ids plus "AV", and tracking noise (correlated
// position jitter, heading noise larger for slow and static objects, velocities consistent
// with the motion), all in the city frame.
#pragma once

#include <string>
#include <vector>

#include "jp/av2/scenario.h"
#include "jp/core/status.h"
#include "jp/synth/rng.h"
#include "jp/synth/road_layout.h"
#include "jp/synth/traffic_sim.h"

namespace jp::synth {

struct ObservationConfig {
  double sensor_range_m = 90.0;        // objects farther from the AV are not tracked
  double position_noise_m = 0.03;      // base position jitter of a tracked object, m (1 sigma)
  double range_noise_per_m = 0.0006;   // extra position jitter per metre of range
  double heading_noise_rad = 0.01;     // heading jitter of a moving vehicle, rad
  double slow_heading_noise_rad = 0.08;  // extra heading jitter of slow / static objects, rad
  double velocity_noise_mps = 0.04;    // velocity jitter, m/s (plus 1.5 % of the speed)
  double noise_correlation = 0.85;     // AR(1) coefficient of the jitter between steps
  double identity_switch_rate = 0.12;  // probability that a partial track is split in two
  int min_track_steps = 5;             // shorter visible runs are dropped

  Status validate() const;
};

// Which agents play which role (chosen by the generator from the interactions).
struct TrackRoles {
  int av = -1;               // agent index of the ego vehicle
  int focal = -1;            // agent index of the focal track
  std::vector<int> scored;   // agent indices of the scored tracks
};

struct ObservedTracks {
  std::vector<av2::Track> tracks;   // sorted by track id (numeric ids, then "AV")
  std::vector<int> track_agent;     // per track: agent index in the simulation result
  std::string focal_track_id;
};

// Distance below which an agent counts as seen by the AV at a step.
bool visible_from_av(const SimulationResult& sim, int av, int agent, int step, double range_m);

// causal = false: one random stream for the whole scene (the default generator). causal = true
// (interaction mode): every random choice about an agent's rows at a timestep depends only on
// that agent, its run of visibility start and the steps up to it (own streams per agent, id
// increments in order of first appearance, identity switches placed from the run start), so two
// simulations that agree up to a step give tracks that agree up to that step, as long as the
// visible runs and track categories agree (the generator checks that).
ObservedTracks observe(const SimulationResult& sim, const TrackRoles& roles,
                       const CityTransform& city, const ObservationConfig& config, Rng& rng,
                       bool causal = false);

}  // namespace jp::synth
