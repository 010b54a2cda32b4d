#include "jp/synth/observation.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace jp::synth {

namespace {

using av2::ObjectType;
using av2::TrackCategory;

struct Segment {
  int agent = -1;
  int first = 0;  // timesteps, inclusive
  int last = 0;
};

// Correlated (AR(1)) zero-mean jitter with a given stationary standard deviation.
class Jitter {
 public:
  Jitter(double rho, Rng* rng) : rho_(rho), scale_(std::sqrt(1.0 - rho * rho)), rng_(rng) {
    value_ = rng_->normal();
  }
  double next(double sigma) {
    value_ = rho_ * value_ + scale_ * rng_->normal();
    return sigma * value_;
  }

 private:
  double rho_;
  double scale_;
  Rng* rng_;
  double value_ = 0.0;
};

bool is_vehicle_like(ObjectType type) {
  return type == ObjectType::kVehicle || type == ObjectType::kBus ||
         type == ObjectType::kMotorcyclist || type == ObjectType::kCyclist;
}

}  // namespace

Status ObservationConfig::validate() const {
  if (!(sensor_range_m > 10.0)) return Status::error("observation.sensor_range_m must be > 10");
  if (position_noise_m < 0.0 || range_noise_per_m < 0.0 || heading_noise_rad < 0.0 ||
      slow_heading_noise_rad < 0.0 || velocity_noise_mps < 0.0) {
    return Status::error("observation noise levels must be >= 0");
  }
  if (!(noise_correlation >= 0.0 && noise_correlation < 1.0)) {
    return Status::error("observation.noise_correlation must be in [0, 1)");
  }
  if (identity_switch_rate < 0.0 || identity_switch_rate > 1.0) {
    return Status::error("observation.identity_switch_rate must be in [0, 1]");
  }
  if (min_track_steps < 1 || min_track_steps > av2::kNumTimesteps) {
    return Status::error("observation.min_track_steps must be in [1, 110]");
  }
  return Status::ok();
}

bool visible_from_av(const SimulationResult& sim, int av, int agent, int step, double range_m) {
  const TruthState& a = sim.agents[static_cast<size_t>(av)].states[static_cast<size_t>(step)];
  const TruthState& b = sim.agents[static_cast<size_t>(agent)].states[static_cast<size_t>(step)];
  if (!a.present || !b.present) return false;
  const double dx = a.x - b.x;
  const double dy = a.y - b.y;
  return dx * dx + dy * dy <= range_m * range_m;
}

ObservedTracks observe(const SimulationResult& sim, const TrackRoles& roles,
                       const CityTransform& city, const ObservationConfig& config, Rng& rng,
                       bool causal) {
  const Rng base = rng;
  auto stream = [&](uint64_t what, int agent, int step) {
    return base.fork(hash_combine(hash_combine(what, static_cast<uint64_t>(agent)), static_cast<uint64_t>(step)));
  };
  const int num_agents = static_cast<int>(sim.agents.size());
  const int T = av2::kNumTimesteps;
  std::vector<uint8_t> is_scored(static_cast<size_t>(num_agents), 0);
  for (int s : roles.scored) is_scored[static_cast<size_t>(s)] = 1;

  // Visible runs per agent, split by identity switches.
  std::vector<Segment> segments;
  for (int agent = 0; agent < num_agents; ++agent) {
    const bool special = agent == roles.av || agent == roles.focal || is_scored[static_cast<size_t>(agent)];
    int t = 0;
    while (t < T) {
      const bool vis = agent == roles.av ? sim.agents[static_cast<size_t>(agent)].states[static_cast<size_t>(t)].present
                                         : visible_from_av(sim, roles.av, agent, t, config.sensor_range_m);
      if (!vis) {
        ++t;
        continue;
      }
      int end = t;
      while (end + 1 < T &&
             (agent == roles.av ? sim.agents[static_cast<size_t>(agent)].states[static_cast<size_t>(end + 1)].present
                                : visible_from_av(sim, roles.av, agent, end + 1, config.sensor_range_m))) {
        ++end;
      }
      const int length = end - t + 1;
      if (causal) {
        // The switch is placed from the run start, whatever the run's end.
        Rng run_rng = stream(0x5e9, agent, t);
        const bool switch_id = !special && run_rng.bernoulli(config.identity_switch_rate);
        const int cut = t + config.min_track_steps + run_rng.uniform_int(0, 99);
        const int gap = run_rng.uniform_int(1, 5);
        if (switch_id && cut <= end - config.min_track_steps - 5) {
          segments.push_back({agent, t, cut});
          if (end - (cut + gap) + 1 >= config.min_track_steps) segments.push_back({agent, cut + gap, end});
        } else if (length >= config.min_track_steps || special) {
          segments.push_back({agent, t, end});
        }
      } else if (!special && length >= 2 * config.min_track_steps + 6 && rng.bernoulli(config.identity_switch_rate)) {
        // The tracker loses the object for a moment and re-acquires it under a new id.
        const int cut = rng.uniform_int(t + config.min_track_steps, end - config.min_track_steps - 5);
        const int gap = rng.uniform_int(1, 5);
        segments.push_back({agent, t, cut});
        if (end - (cut + gap) + 1 >= config.min_track_steps) segments.push_back({agent, cut + gap, end});
      } else if (length >= config.min_track_steps || special) {
        segments.push_back({agent, t, end});
      }
      t = end + 1;
    }
  }

  // Numeric ids in order of first appearance (then agent), AV gets "AV".
  std::stable_sort(segments.begin(), segments.end(), [](const Segment& a, const Segment& b) {
    return a.first != b.first ? a.first < b.first : a.agent < b.agent;
  });
  Rng id_rng = stream(0x1d, -1, 0);
  Rng& ids = causal ? id_rng : rng;
  int64_t next_id = 100000 + static_cast<int64_t>(ids.uniform_int(0, 700000));
  ObservedTracks out;
  struct Pending {
    std::string id;
    Segment segment;
  };
  std::vector<Pending> pending;
  for (const Segment& segment : segments) {
    std::string id;
    if (segment.agent == roles.av) {
      id = "AV";
    } else {
      next_id += ids.uniform_int(1, 3);
      id = std::to_string(next_id);
    }
    pending.push_back({id, segment});
  }
  // Sorted by id as strings: all numeric ids have the same number of digits, "AV" comes last.
  std::sort(pending.begin(), pending.end(),
            [](const Pending& a, const Pending& b) { return a.id < b.id; });

  for (const Pending& item : pending) {
    const Segment& seg = item.segment;
    const AgentRecord& record = sim.agents[static_cast<size_t>(seg.agent)];
    Rng track_rng = stream(0x7a, seg.agent, seg.first);
    Rng& noise = causal ? track_rng : rng;
    av2::Track track;
    track.track_id = item.id;
    track.object_type = record.object_type;
    const bool full = seg.first == 0 && seg.last == T - 1;
    if (seg.agent == roles.focal) {
      track.category = TrackCategory::kFocalTrack;
      out.focal_track_id = item.id;
    } else if (is_scored[static_cast<size_t>(seg.agent)] && full) {
      track.category = TrackCategory::kScoredTrack;
    } else if (full && (!record.is_static || noise.bernoulli(0.4))) {
      track.category = TrackCategory::kUnscoredTrack;
    } else {
      track.category = TrackCategory::kTrackFragment;
    }
    // Noise model.
    const bool av = seg.agent == roles.av;
    const bool vehicle = is_vehicle_like(record.object_type);
    const bool pedestrian = record.object_type == ObjectType::kPedestrian;
    Jitter jx(config.noise_correlation, &noise);
    Jitter jy(config.noise_correlation, &noise);
    Jitter jh(config.noise_correlation, &noise);
    Jitter jvx(config.noise_correlation, &noise);
    Jitter jvy(config.noise_correlation, &noise);
    // Static objects keep a constant heading bias (box orientation estimate).
    const double static_bias = record.is_static ? noise.normal(0.0, config.slow_heading_noise_rad) : 0.0;
    track.states.reserve(static_cast<size_t>(seg.last - seg.first + 1));
    for (int t = seg.first; t <= seg.last; ++t) {
      const TruthState& s = record.states[static_cast<size_t>(t)];
      const TruthState& ego = sim.agents[static_cast<size_t>(roles.av)].states[static_cast<size_t>(t)];
      const double range = std::hypot(s.x - ego.x, s.y - ego.y);
      const double speed = std::hypot(s.vx, s.vy);
      double sigma_p = config.position_noise_m + config.range_noise_per_m * range;
      if (pedestrian) sigma_p *= 1.5;
      if (record.is_static) sigma_p *= 0.6;
      double sigma_h = config.heading_noise_rad +
                       config.slow_heading_noise_rad * std::exp(-speed / (pedestrian ? 0.7 : 2.0));
      if (pedestrian) sigma_h += 0.04;
      double sigma_v = config.velocity_noise_mps + 0.015 * speed;
      if (av) {
        sigma_p = 0.005;
        sigma_h = 0.002;
        sigma_v = 0.01;
      }
      if (!vehicle && !pedestrian && !av) sigma_h = 0.5 * config.slow_heading_noise_rad;
      const Vec2 p_W = city.point_to_city({s.x + jx.next(sigma_p), s.y + jy.next(sigma_p)});
      const Vec2 v_W = city.vector_to_city({s.vx + jvx.next(sigma_v), s.vy + jvy.next(sigma_v)});
      av2::ObjectState state;
      state.timestep = t;
      state.observed = t < av2::kNumObservedSteps;
      state.x_W = p_W.x;
      state.y_W = p_W.y;
      state.heading_W = city.heading_to_city(s.heading + static_bias + jh.next(sigma_h));
      state.vx_W = v_W.x;
      state.vy_W = v_W.y;
      track.states.push_back(state);
    }
    out.tracks.push_back(std::move(track));
    out.track_agent.push_back(seg.agent);
  }
  return out;
}

}  // namespace jp::synth
