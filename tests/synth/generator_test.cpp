// The scenario generator over a few hundred scenarios: determinism, AV2 track semantics,
// physical plausibility of the ground truth (checked here independently of the generator's own
// truth_checks), tracking noise and headings, layouts, and the statistic that the interactions
// are real (constant-velocity extrapolation fails in a substantial share of junction scenarios).
//
// The sample is generated once and streamed through the checks (keeping every scenario in memory
// would cost ~1 MB each); one TEST asserts the whole report, block by block.
#include "jp/synth/generator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "jp/av2/types.h"
#include "jp/synth/geometry.h"

namespace jp::synth {
namespace {

using av2::ObjectType;
using av2::TrackCategory;
constexpr int kT = av2::kNumTimesteps;
constexpr double kDt = 1.0 / av2::kStepHz;

constexpr uint64_t kSampleSeed = 20240611;
constexpr int kSampleSize = 360;

// Limits asserted here (the simulation's own limits are lower: kMaxBrake 6.5 m/s^2).
constexpr double kMaxAccel = 8.0;            // m/s^2, from consecutive true velocities
constexpr double kMaxYawRate = 1.5;          // rad/s, vehicles, buses, cyclists, motorcyclists
constexpr double kSpeedMargin = 1.12;        // speeds <= margin * highest limit + slack
constexpr double kSpeedSlack = 0.5;          // m/s
constexpr double kMaxPedestrianSpeed = 3.0;  // m/s
// The constant-velocity statistic (docs/synth.md records the measured figures).
constexpr double kMissThreshold = 2.0;  // m, the AV2 miss-rate threshold on FDE
constexpr double kMinFailureShare =
    0.75;  // share of junction/merge scenarios with CV collision or miss
constexpr double kMinCollisionShare =
    0.15;  // share of junction/merge scenarios with a CV collision

bool is_vehicle(ObjectType type) {
  return type == ObjectType::kVehicle || type == ObjectType::kBus;
}
bool turns_like_vehicle(ObjectType type) {
  return is_vehicle(type) || type == ObjectType::kCyclist || type == ObjectType::kMotorcyclist;
}

Footprint footprint_of(const AgentRecord& agent, Vec2 center, double heading) {
  Footprint f;
  f.center = center;
  f.heading = heading;
  if (agent.object_type == ObjectType::kPedestrian) {
    f.is_disc = true;
    f.half_length = f.half_width = 0.5 * agent.width;
  } else {
    f.half_length = 0.5 * agent.length;
    f.half_width = 0.5 * agent.width;
  }
  return f;
}

std::vector<Vec2> ring_2d(const std::vector<av2::Point3>& points) {
  std::vector<Vec2> ring;
  for (const av2::Point3& p : points) ring.push_back({p.x, p.y});
  return ring;
}

// Failures collected per property (a few examples each) plus counters for the statistics.
struct Findings {
  std::vector<std::string> examples;
  int64_t count = 0;
  void add(std::string text) {
    ++count;
    if (examples.size() < 5) examples.push_back(std::move(text));
  }
  std::string summary() const {
    std::string out = std::to_string(count) + " violations";
    for (const std::string& e : examples) out += "\n  " + e;
    return out;
  }
};

struct CvStats {
  int scenarios = 0;
  int focal_miss = 0;  // focal FDE > 2 m
  int any_miss = 0;    // focal or a scored agent FDE > 2 m
  int collision = 0;   // two extrapolated focal/scored agents overlap
  int collision_or_miss = 0;
  double focal_fde_sum = 0.0;
};

struct SampleReport {
  Findings determinism, overlaps, accel, yaw, speed, offroad, velocity_consistency;
  Findings categories, av_track, track_form, object_types, headings, noise, attempts, focal_role;
  std::array<int, kNumLayoutKinds> per_layout{};
  std::array<int64_t, av2::kNumObjectTypes> tracks_per_type{};
  std::array<int64_t, av2::kNumTrackCategories> tracks_per_category{};
  int64_t partial_fragments = 0;
  int64_t future_only_tracks = 0;
  int64_t tracks_ending_early = 0;
  int64_t scored_tracks = 0;
  int scenarios_with_scored = 0;
  int64_t extra_attempts = 0;
  std::array<CvStats, kNumLayoutKinds> cv{};
  std::set<std::string> ids;
};

std::string where(const GeneratedScenario& g, int64_t index) {
  return "scenario " + std::to_string(index) + " (" + std::string(to_string(g.layout)) + ")";
}

void check_truth(const GeneratedScenario& g, int64_t index, SampleReport& r) {
  const size_t n = g.truth.size();
  std::vector<std::vector<Vec2>> areas;
  for (const av2::DrivableArea& area : g.map.drivable_areas())
    areas.push_back(ring_2d(area.boundary_W));
  const double max_speed = kSpeedMargin * g.max_speed_limit_mps + kSpeedSlack;
  for (size_t i = 0; i < n; ++i) {
    const AgentRecord& a = g.truth[i];
    for (int t = 0; t < kT; ++t) {
      const TruthState& s = a.states[static_cast<size_t>(t)];
      if (!s.present) continue;
      const std::string at =
          where(g, index) + " agent " + std::to_string(i) + " step " + std::to_string(t);
      const double speed = std::hypot(s.vx, s.vy);
      if (speed > max_speed) r.speed.add(at + ": speed " + std::to_string(speed));
      if (a.object_type == ObjectType::kPedestrian && speed > kMaxPedestrianSpeed) {
        r.speed.add(at + ": pedestrian speed " + std::to_string(speed));
      }
      if (is_vehicle(a.object_type)) {
        const bool inside =
            std::any_of(areas.begin(), areas.end(), [&](const std::vector<Vec2>& ring) {
              return point_in_polygon({s.x, s.y}, ring);
            });
        if (!inside) r.offroad.add(at + ": vehicle centre outside every drivable area");
      }
      if (t == 0 || !a.states[static_cast<size_t>(t - 1)].present) continue;
      const TruthState& p = a.states[static_cast<size_t>(t - 1)];
      const double accel = std::hypot(s.vx - p.vx, s.vy - p.vy) / kDt;
      if (accel > kMaxAccel) r.accel.add(at + ": acceleration " + std::to_string(accel));
      if (turns_like_vehicle(a.object_type)) {
        const double yaw_rate = std::abs(angle_diff(s.heading, p.heading)) / kDt;
        if (yaw_rate > kMaxYawRate) r.yaw.add(at + ": yaw rate " + std::to_string(yaw_rate));
      }
      // Positions move with the reported velocities (trapezoidal rule, 0.3 m/s slack).
      const double ex = (s.x - p.x) / kDt - 0.5 * (s.vx + p.vx);
      const double ey = (s.y - p.y) / kDt - 0.5 * (s.vy + p.vy);
      if (std::hypot(ex, ey) > 0.3) {
        r.velocity_consistency.add(at + ": displacement / velocity mismatch " +
                                   std::to_string(std::hypot(ex, ey)) + " m/s");
      }
      // Heading follows the direction of travel for moving vehicles.
      if (turns_like_vehicle(a.object_type) && speed > 1.0) {
        const double travel = std::atan2(s.vy, s.vx);
        if (std::abs(angle_diff(travel, s.heading)) > 0.2) {
          r.headings.add(at + ": true heading off the velocity by " +
                         std::to_string(angle_diff(travel, s.heading)));
        }
      }
    }
  }
  // Overlaps, footprint-aware, every pair (static objects included).
  for (int t = 0; t < kT; ++t) {
    for (size_t i = 0; i < n; ++i) {
      const TruthState& si = g.truth[i].states[static_cast<size_t>(t)];
      if (!si.present) continue;
      const Footprint fi = footprint_of(g.truth[i], {si.x, si.y}, si.heading);
      const double ri = std::hypot(fi.half_length, fi.half_width);
      for (size_t j = i + 1; j < n; ++j) {
        const TruthState& sj = g.truth[j].states[static_cast<size_t>(t)];
        if (!sj.present) continue;
        const Footprint fj = footprint_of(g.truth[j], {sj.x, sj.y}, sj.heading);
        const double rj = std::hypot(fj.half_length, fj.half_width);
        if (std::hypot(si.x - sj.x, si.y - sj.y) > ri + rj) continue;
        if (footprints_overlap(fi, fj)) {
          r.overlaps.add(where(g, index) + " step " + std::to_string(t) + ": agents " +
                         std::to_string(i) + " (" +
                         std::string(av2::to_string(g.truth[i].object_type)) + ") and " +
                         std::to_string(j) + " (" +
                         std::string(av2::to_string(g.truth[j].object_type)) + ") overlap");
        }
      }
    }
  }
}

void check_tracks(const GeneratedScenario& g, int64_t index, SampleReport& r) {
  const av2::Scenario& s = g.scenario;
  const std::string at = where(g, index);
  if (s.num_timestamps != kT)
    r.track_form.add(at + ": num_timestamps " + std::to_string(s.num_timestamps));
  if (g.track_agent.size() != s.tracks.size()) r.track_form.add(at + ": track_agent size mismatch");
  int focal_count = 0;
  int scored = 0;
  std::set<std::string> ids;
  int64_t rows = 0;
  for (size_t k = 0; k < s.tracks.size(); ++k) {
    const av2::Track& track = s.tracks[k];
    const std::string tat = at + " track " + track.track_id;
    rows += static_cast<int64_t>(track.states.size());
    if (!ids.insert(track.track_id).second) r.track_form.add(tat + ": duplicate id");
    if (k > 0 && !(s.tracks[k - 1].track_id < track.track_id))
      r.track_form.add(tat + ": not sorted by id");
    if (track.states.empty()) {
      r.track_form.add(tat + ": no states");
      continue;
    }
    const int type = static_cast<int>(track.object_type);
    if (type < 0 || type >= av2::kNumObjectTypes) {
      r.object_types.add(tat + ": object type out of range");
      continue;
    }
    ++r.tracks_per_type[static_cast<size_t>(type)];
    ++r.tracks_per_category[static_cast<size_t>(track.category)];
    const int agent = g.track_agent[k];
    if (agent < 0 || agent >= static_cast<int>(g.truth.size())) {
      r.track_form.add(tat + ": no truth agent");
      continue;
    }
    const AgentRecord& truth = g.truth[static_cast<size_t>(agent)];
    if (truth.object_type != track.object_type)
      r.object_types.add(tat + ": type differs from the truth");
    const bool full = track.states.size() == static_cast<size_t>(kT);
    for (size_t i = 0; i < track.states.size(); ++i) {
      const av2::ObjectState& st = track.states[i];
      if (i > 0 && st.timestep != track.states[i - 1].timestep + 1) {
        r.track_form.add(tat + ": timesteps not consecutive");
        break;
      }
      if (st.timestep < 0 || st.timestep >= kT ||
          st.observed != (st.timestep < av2::kNumObservedSteps)) {
        r.track_form.add(tat + ": bad timestep / observed flag");
        break;
      }
      if (!std::isfinite(st.x_W) || !std::isfinite(st.y_W) || !std::isfinite(st.vx_W) ||
          !std::isfinite(st.vy_W) || !(std::abs(st.heading_W) <= std::numbers::pi)) {
        r.track_form.add(tat + ": non-finite value or heading outside [-pi, pi]");
        break;
      }
      const TruthState& ts = truth.states[static_cast<size_t>(st.timestep)];
      if (!ts.present) {
        r.noise.add(tat + ": observed while the agent is absent");
        break;
      }
      const double err = std::hypot(st.x_W - ts.x, st.y_W - ts.y);
      if (err > 0.6) r.noise.add(tat + ": position error " + std::to_string(err) + " m");
      const double verr = std::hypot(st.vx_W - ts.vx, st.vy_W - ts.vy);
      if (verr > 0.5 + 0.1 * std::hypot(ts.vx, ts.vy))
        r.noise.add(tat + ": velocity error " + std::to_string(verr) + " m/s");
    }
    // Observed headings follow the observed motion of moving road users (centred 0.4 s chord).
    if (turns_like_vehicle(track.object_type)) {
      for (size_t i = 2; i + 2 < track.states.size(); ++i) {
        const av2::ObjectState& a = track.states[i - 2];
        const av2::ObjectState& b = track.states[i + 2];
        const double dx = b.x_W - a.x_W, dy = b.y_W - a.y_W;
        if (std::hypot(dx, dy) < 0.4 * 3.0) continue;  // slower than 3 m/s
        const double off = angle_diff(std::atan2(dy, dx), track.states[i].heading_W);
        if (std::abs(off) > 0.3) {
          r.headings.add(tat + " step " + std::to_string(track.states[i].timestep) +
                         ": observed heading off the motion by " + std::to_string(off));
        }
      }
    }
    if (track.track_id == "AV") {
      if (!full || track.object_type != ObjectType::kVehicle ||
          track.category != TrackCategory::kUnscoredTrack || agent != g.av_agent) {
        r.av_track.add(tat + ": the AV track must be a full category-1 vehicle track");
      }
    }
    switch (track.category) {
      case TrackCategory::kFocalTrack:
        ++focal_count;
        if (!full || track.track_id != s.focal_track_id || agent != g.focal_agent) {
          r.categories.add(tat + ": focal track not fully observed or not the focal id");
        }
        if (track.object_type == ObjectType::kStatic || truth.is_static) {
          r.categories.add(tat + ": static focal track");
        }
        break;
      case TrackCategory::kScoredTrack:
        ++scored;
        if (!full) r.categories.add(tat + ": scored track not fully observed");
        break;
      case TrackCategory::kUnscoredTrack:
        if (!full) r.categories.add(tat + ": unscored track not fully observed");
        break;
      case TrackCategory::kTrackFragment:
        if (!full) ++r.partial_fragments;
        break;
    }
    if (track.states.front().timestep >= av2::kNumObservedSteps) ++r.future_only_tracks;
    if (track.states.back().timestep < kT - 1) ++r.tracks_ending_early;
  }
  if (!ids.contains("AV")) r.av_track.add(at + ": no AV track");
  if (focal_count != 1) r.categories.add(at + ": " + std::to_string(focal_count) + " focal tracks");
  if (rows != s.num_rows) r.track_form.add(at + ": num_rows differs from the rows");
  r.scored_tracks += scored;
  if (scored > 0) ++r.scenarios_with_scored;
  if (!r.ids.insert(s.scenario_id).second) r.track_form.add(at + ": scenario id repeated");
  static const std::regex kUuid(
      "^[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}$");
  if (!std::regex_match(s.scenario_id, kUuid))
    r.track_form.add(at + ": id not UUID-shaped: " + s.scenario_id);
  if (std::find(kAv2Cities.begin(), kAv2Cities.end(), s.city) == kAv2Cities.end()) {
    r.track_form.add(at + ": unknown city " + s.city);
  }
  const FocalInteraction& fi = g.focal_interaction;
  if (fi.partner < 0 || fi.partner >= static_cast<int>(g.truth.size()) ||
      fi.partner == g.focal_agent || fi.step_end < fi.step_begin) {
    r.focal_role.add(at + ": the focal agent has no interaction partner");
  }
}

// Constant-velocity extrapolation of the focal and scored tracks from timestep 49.
void constant_velocity(const GeneratedScenario& g, SampleReport& r) {
  struct Cv {
    const AgentRecord* truth;
    Vec2 p;
    Vec2 v;
    double heading;
    Vec2 gt_final;
  };
  std::vector<Cv> agents;
  bool focal_miss = false, any_miss = false;
  double focal_fde = 0.0;
  for (size_t k = 0; k < g.scenario.tracks.size(); ++k) {
    const av2::Track& track = g.scenario.tracks[k];
    if (track.category != TrackCategory::kFocalTrack &&
        track.category != TrackCategory::kScoredTrack)
      continue;
    const av2::ObjectState* now = track.state_at(av2::kCurrentStep);
    const av2::ObjectState* last = track.state_at(kT - 1);
    if (now == nullptr || last == nullptr) continue;
    Cv cv{&g.truth[static_cast<size_t>(g.track_agent[k])],
          {now->x_W, now->y_W},
          {now->vx_W, now->vy_W},
          now->heading_W,
          {last->x_W, last->y_W}};
    if (norm(cv.v) > 0.5) cv.heading = std::atan2(cv.v.y, cv.v.x);
    const double horizon_s = (kT - 1 - av2::kCurrentStep) * kDt;
    const double fde = distance(cv.p + horizon_s * cv.v, cv.gt_final);
    if (fde > kMissThreshold) any_miss = true;
    if (track.category == TrackCategory::kFocalTrack) {
      focal_fde = fde;
      focal_miss = fde > kMissThreshold;
    }
    agents.push_back(cv);
  }
  bool collision = false;
  for (int step = av2::kCurrentStep + 1; step < kT && !collision; ++step) {
    const double dt = (step - av2::kCurrentStep) * kDt;
    for (size_t a = 0; a < agents.size() && !collision; ++a) {
      for (size_t b = a + 1; b < agents.size() && !collision; ++b) {
        collision = footprints_overlap(
            footprint_of(*agents[a].truth, agents[a].p + dt * agents[a].v, agents[a].heading),
            footprint_of(*agents[b].truth, agents[b].p + dt * agents[b].v, agents[b].heading));
      }
    }
  }
  CvStats& stats = r.cv[static_cast<size_t>(g.layout)];
  ++stats.scenarios;
  stats.focal_miss += focal_miss;
  stats.any_miss += any_miss;
  stats.collision += collision;
  stats.collision_or_miss += collision || any_miss;
  stats.focal_fde_sum += focal_fde;
}

bool same_scenario(const GeneratedScenario& a, const GeneratedScenario& b) {
  if (a.scenario.scenario_id != b.scenario.scenario_id || a.scenario.city != b.scenario.city ||
      a.scenario.focal_track_id != b.scenario.focal_track_id ||
      a.scenario.start_timestamp_ns != b.scenario.start_timestamp_ns ||
      a.scenario.tracks.size() != b.scenario.tracks.size() || !(a.map == b.map) ||
      a.layout != b.layout || a.truth.size() != b.truth.size()) {
    return false;
  }
  for (size_t k = 0; k < a.scenario.tracks.size(); ++k) {
    const av2::Track& ta = a.scenario.tracks[k];
    const av2::Track& tb = b.scenario.tracks[k];
    if (ta.track_id != tb.track_id || ta.object_type != tb.object_type ||
        ta.category != tb.category || ta.states.size() != tb.states.size()) {
      return false;
    }
    for (size_t i = 0; i < ta.states.size(); ++i) {
      const av2::ObjectState& x = ta.states[i];
      const av2::ObjectState& y = tb.states[i];
      if (x.timestep != y.timestep || x.x_W != y.x_W || x.y_W != y.y_W ||
          x.heading_W != y.heading_W || x.vx_W != y.vx_W || x.vy_W != y.vy_W) {
        return false;
      }
    }
  }
  return true;
}

const SampleReport& sample_report() {
  static const SampleReport report = [] {
    SampleReport r;
    GeneratorConfig config;
    config.seed = kSampleSeed;
    const ScenarioGenerator generator(config);
    const ScenarioGenerator twin(config);
    for (int64_t index = 0; index < kSampleSize; ++index) {
      const GeneratedScenario g = generator.generate(index);
      ++r.per_layout[static_cast<size_t>(g.layout)];
      r.extra_attempts += g.attempts - 1;
      // The library's own checks (which the generator applies in the layout frame) agree in the
      // city frame on what it returned.
      std::vector<std::vector<Vec2>> areas;
      for (const av2::DrivableArea& area : g.map.drivable_areas())
        areas.push_back(ring_2d(area.boundary_W));
      const PlausibilityReport checked =
          check_plausibility(g.truth, areas, g.max_speed_limit_mps, config.limits);
      if (!checked.ok()) r.attempts.add(where(g, index) + ": " + checked.first_problem);
      // Regenerating (same or another generator, other indices in between) gives the same scenario.
      if (index % 40 == 0 && !same_scenario(g, twin.generate(index))) {
        r.determinism.add(where(g, index) + ": regenerated scenario differs");
      }
      check_truth(g, index, r);
      check_tracks(g, index, r);
      constant_velocity(g, r);
    }
    return r;
  }();
  return report;
}

TEST(SynthGenerator, ScenarioIdsAreUuidShapedAndDistinct) {
  const std::regex uuid("^[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}$");
  std::set<std::string> ids;
  for (uint64_t seed : {1u, 2u}) {
    for (int64_t index = 0; index < 200; ++index) {
      const std::string id = scenario_uuid(seed, index);
      EXPECT_TRUE(std::regex_match(id, uuid)) << id;
      EXPECT_EQ(id, scenario_uuid(seed, index));
      ids.insert(id);
    }
  }
  EXPECT_EQ(ids.size(), 400u);
}

TEST(SynthGenerator, RejectsBadConfig) {
  GeneratorConfig config;
  config.layouts.clear();
  EXPECT_FALSE(config.validate());
  config = GeneratorConfig{};
  config.max_traffic_level = 1.5;
  EXPECT_FALSE(config.validate());
  config = GeneratorConfig{};
  config.observation.sensor_range_m = 5.0;
  EXPECT_FALSE(config.validate());
  EXPECT_TRUE(GeneratorConfig{}.validate());
}

TEST(SynthGenerator, SameSeedSameScenarioDifferentSeedDifferent) {
  GeneratorConfig config;
  config.seed = 99;
  const ScenarioGenerator a(config);
  const ScenarioGenerator b(config);
  config.seed = 100;
  const ScenarioGenerator c(config);
  for (int64_t index : {0, 7, 13}) {
    const GeneratedScenario x = a.generate(index);
    EXPECT_TRUE(same_scenario(x, b.generate(index))) << index;
    EXPECT_FALSE(same_scenario(x, c.generate(index))) << index;
  }
}

TEST(SynthGenerator, StripFutureKeepsOnlyObservedRows) {
  GeneratorConfig config;
  config.seed = 5;
  GeneratedScenario g = ScenarioGenerator(config).generate(3);
  av2::Scenario s = g.scenario;
  strip_future(s);
  EXPECT_EQ(s.num_timestamps, kT);
  EXPECT_FALSE(s.has_future());
  int64_t rows = 0;
  for (const av2::Track& track : s.tracks) {
    ASSERT_FALSE(track.states.empty());
    EXPECT_LT(track.states.back().timestep, av2::kNumObservedSteps);
    rows += static_cast<int64_t>(track.states.size());
  }
  EXPECT_EQ(rows, s.num_rows);
  ASSERT_NE(s.find_track("AV"), nullptr);
  EXPECT_EQ(s.focal_track().states.size(), static_cast<size_t>(av2::kNumObservedSteps));
  EXPECT_LT(s.tracks.size(), g.scenario.tracks.size()) << "future-only tracks must be dropped";
}

TEST(SynthGenerator, LayoutSubsetIsHonoured) {
  GeneratorConfig config;
  config.seed = 3;
  config.layouts = {LayoutKind::kMerge};
  const ScenarioGenerator generator(config);
  for (int64_t index = 0; index < 5; ++index)
    EXPECT_EQ(generator.generate(index).layout, LayoutKind::kMerge);
}

// One test over the whole sample (it takes a few seconds to generate, and CTest runs every test
// in its own process): each block names the property it checks.
TEST(SynthGenerator, SampleOfScenariosIsPlausibleAndInteracting) {
  const SampleReport& r = sample_report();
  EXPECT_EQ(r.determinism.count, 0) << r.determinism.summary();
  {
    SCOPED_TRACE("EveryAcceptedScenarioPassesTheLibraryChecks");
    EXPECT_EQ(r.attempts.count, 0) << r.attempts.summary();
  }
  {
    SCOPED_TRACE("NoGroundTruthOverlaps");
    EXPECT_EQ(r.overlaps.count, 0) << r.overlaps.summary();
  }
  {
    SCOPED_TRACE("AccelerationsAndYawRatesWithinLimits");
    EXPECT_EQ(r.accel.count, 0) << r.accel.summary();
    EXPECT_EQ(r.yaw.count, 0) << r.yaw.summary();
    EXPECT_EQ(r.velocity_consistency.count, 0) << r.velocity_consistency.summary();
  }
  {
    SCOPED_TRACE("SpeedsWithinTheLayoutLimits");
    EXPECT_EQ(r.speed.count, 0) << r.speed.summary();
  }
  {
    SCOPED_TRACE("VehiclesStayOnTheDrivableArea");
    EXPECT_EQ(r.offroad.count, 0) << r.offroad.summary();
  }
  {
    SCOPED_TRACE("HeadingsFollowTheMotion");
    EXPECT_EQ(r.headings.count, 0) << r.headings.summary();
    EXPECT_EQ(r.noise.count, 0) << r.noise.summary();
  }
  {
    SCOPED_TRACE("TracksAreWellFormed");
    EXPECT_EQ(r.track_form.count, 0) << r.track_form.summary();
    EXPECT_EQ(r.object_types.count, 0) << r.object_types.summary();
  }
  {
    SCOPED_TRACE("Av2CategoryRules");
    EXPECT_EQ(r.categories.count, 0) << r.categories.summary();
    EXPECT_EQ(r.av_track.count, 0) << r.av_track.summary();
    EXPECT_EQ(r.focal_role.count, 0) << r.focal_role.summary();
    EXPECT_EQ(r.tracks_per_category[3], kSampleSize);
    // Scored tracks exist in most scenarios; fragments are partial, some only in the future.
    EXPECT_GT(r.scenarios_with_scored, kSampleSize / 2);
    EXPECT_GT(r.partial_fragments, r.tracks_per_category[0] / 2);
    EXPECT_GT(r.future_only_tracks, kSampleSize / 4);
    EXPECT_GT(r.tracks_ending_early, kSampleSize / 4);
  }
  {
    SCOPED_TRACE("EveryLayoutAndRoadUserAppears");
    for (int kind = 0; kind < kNumLayoutKinds; ++kind) {
      EXPECT_GT(r.per_layout[static_cast<size_t>(kind)], kSampleSize / 10)
          << to_string(static_cast<LayoutKind>(kind));
    }
    for (ObjectType type : {ObjectType::kVehicle, ObjectType::kPedestrian, ObjectType::kCyclist,
                            ObjectType::kBus, ObjectType::kMotorcyclist, ObjectType::kStatic}) {
      EXPECT_GT(r.tracks_per_type[static_cast<size_t>(type)], 0) << av2::to_string(type);
    }
  }
  // The interactions are real: a constant-velocity forecast of the focal and scored agents from
  // timestep 49 misses (FDE > 2 m) or predicts a collision in a substantial share of the junction
  // and merge scenarios. The measured figures are recorded in docs/synth.md.
  {
    SCOPED_TRACE("ConstantVelocityFailsInJunctionAndMergeScenarios");
    CvStats interacting;
    for (LayoutKind kind :
         {LayoutKind::kIntersection, LayoutKind::kTJunction, LayoutKind::kMerge}) {
      const CvStats& s = r.cv[static_cast<size_t>(kind)];
      interacting.scenarios += s.scenarios;
      interacting.focal_miss += s.focal_miss;
      interacting.any_miss += s.any_miss;
      interacting.collision += s.collision;
      interacting.collision_or_miss += s.collision_or_miss;
      interacting.focal_fde_sum += s.focal_fde_sum;
    }
    for (int kind = 0; kind < kNumLayoutKinds; ++kind) {
      const CvStats& s = r.cv[static_cast<size_t>(kind)];
      if (s.scenarios == 0) continue;
      std::printf(
          "[ cv stats ] %-12s n=%3d focal miss %.2f, any miss %.2f, collision %.2f, "
          "collision or miss %.2f, mean focal FDE %.2f m\n",
          std::string(to_string(static_cast<LayoutKind>(kind))).c_str(), s.scenarios,
          1.0 * s.focal_miss / s.scenarios, 1.0 * s.any_miss / s.scenarios,
          1.0 * s.collision / s.scenarios, 1.0 * s.collision_or_miss / s.scenarios,
          s.focal_fde_sum / s.scenarios);
    }
    std::printf("[ cv stats ] scored tracks %.2f per scenario, %.2f extra attempts per scenario\n",
                1.0 * static_cast<double>(r.scored_tracks) / kSampleSize,
                1.0 * static_cast<double>(r.extra_attempts) / kSampleSize);
    ASSERT_GT(interacting.scenarios, kSampleSize / 2);
    EXPECT_GE(1.0 * interacting.collision_or_miss / interacting.scenarios, kMinFailureShare);
    EXPECT_GE(1.0 * interacting.collision / interacting.scenarios, kMinCollisionShare);
  }
}

}  // namespace
}  // namespace jp::synth
