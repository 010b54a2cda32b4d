// SIMPL scene preprocessing on synthetic inputs (no shared files): padding, drop rules and their
// quirk, bucket order, test mode, degenerate lanes, RPE properties, reference numerics.
#include "jp/scene/simpl_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "jp/scene/actor_selection.h"
#include "jp/scene/lane_tokens.h"
#include "jp/scene/reference_numerics.h"
#include "jp/scene/rpe.h"
#include "scene/synthetic_scene.h"

namespace jp::scene {
namespace {

using jp::testing::base_scenario;
using jp::testing::make_map;
using jp::testing::make_track;
using jp::testing::steps;
using jp::testing::straight_lane;

av2::StaticMap default_map() {
  return make_map({straight_lane(100, -50, 150, 0), straight_lane(101, -50, 150, 3.5)});
}

int actor_index(const SimplScene& scene, const std::string& id) {
  for (int a = 0; a < scene.num_actors; ++a) {
    if (scene.track_ids[a] == id) return a;
  }
  return -1;
}

TEST(SimplScene, GapsAndLeadingStepsTakeTheNearestObservationAndZeroVelocity) {
  av2::Scenario scenario = base_scenario();
  std::vector<int> ts = steps(5, 20);
  for (int t = 30; t < 110; ++t) ts.push_back(t);
  scenario.tracks.push_back(make_track("7", av2::TrackCategory::kScoredTrack, ts, 2.0, 0.5));
  auto scene = build_simpl_scene(scenario, default_map());
  ASSERT_TRUE(scene) << scene.error();
  const int a = actor_index(*scene, "7");
  ASSERT_EQ(a, 2);
  const int T = scene->num_steps;
  ASSERT_EQ(T, 110);
  const auto pos = [&](int t, int c) { return scene->raw_pos_W[(a * T + t) * 2 + c]; };
  const auto has = [&](int t) { return scene->has_flags[a * T + t]; };
  for (int t = 0; t < 5; ++t) {  // leading: the first observation (t = 5)
    EXPECT_EQ(has(t), 0);
    EXPECT_EQ(pos(t, 0), pos(5, 0));
    EXPECT_EQ(pos(t, 1), pos(5, 1));
    EXPECT_EQ(scene->raw_ang_W[a * T + t], scene->raw_ang_W[a * T + 5]);
  }
  for (int t = 20; t < 30; ++t) {  // gap: the previous observation (t = 19)
    EXPECT_EQ(has(t), 0);
    EXPECT_EQ(pos(t, 0), pos(19, 0));
    EXPECT_EQ(scene->raw_ang_W[a * T + t], scene->raw_ang_W[a * T + 19]);
    EXPECT_EQ(scene->raw_vel_W[(a * T + t) * 2], 0.0f);
    for (int c = 0; c < kNumActorTypes; ++c) {
      EXPECT_EQ(scene->actor_type[(a * T + t) * kNumActorTypes + c], 0);
    }
  }
  EXPECT_EQ(has(30), 1);
  EXPECT_EQ(pos(30, 0), static_cast<float>(2.0 + 30));
  EXPECT_EQ(scene->raw_vel_W[(a * T + 30) * 2], 10.0f);
  EXPECT_EQ(scene->actor_type[(a * T + 30) * kNumActorTypes + kActorTypeVehicle], 1);
  // ACTORS (steps 2..49): zero displacement inside the padded spans, a jump at t = 30.
  const int H = scene->num_history_steps;
  const float* f = &scene->actor_features[static_cast<size_t>(a) * kActorChannels * H];
  for (int t = 21; t < 30; ++t) {
    EXPECT_EQ(f[kActorDx * H + (t - kActorFirstStep)], 0.0f) << t;
    EXPECT_EQ(f[kActorHas * H + (t - kActorFirstStep)], 0.0f) << t;
  }
  EXPECT_NEAR(f[kActorDx * H + (30 - kActorFirstStep)], 11.0, 0.05);  // ~ R(-0.059) (11, 0.11)
  EXPECT_EQ(f[kActorHas * H + (30 - kActorFirstStep)], 1.0f);
  EXPECT_EQ(f[kActorVx * H + (25 - kActorFirstStep)], 0.0f);
}

TEST(SimplScene, DropRulesAndBucketOrder) {
  av2::Scenario scenario = base_scenario();
  using C = av2::TrackCategory;
  scenario.tracks.push_back(
      make_track("20", C::kTrackFragment, steps(40, 60), 5, 1));  // late start
  scenario.tracks.push_back(make_track("21", C::kUnscoredTrack, steps(0, 50), 5, 1));
  scenario.tracks.push_back(make_track("22", C::kScoredTrack, steps(0, 110), 5, 1));
  scenario.tracks.push_back(
      make_track("23", C::kTrackFragment, steps(60, 80), 5, 1));  // future only
  scenario.tracks.push_back(make_track("24", C::kUnscoredTrack, steps(0, 40), 5, 1));  // gone at 49
  scenario.tracks.push_back(make_track("25", C::kTrackFragment, steps(0, 60), 5, 40));  // far
  scenario.tracks.push_back(
      make_track("26", C::kScoredTrack, steps(0, 110), 5, 40));  // far, scored
  scenario.tracks.push_back(
      make_track("27", C::kUnscoredTrack, steps(0, 60), 5, 23.6));                  // > 20.1 m
  scenario.tracks.push_back(make_track("28", C::kFocalTrack, steps(0, 60), 5, 1));  // no bucket
  jp::testing::sort_tracks(scenario);
  auto scene = build_simpl_scene(scenario, default_map());
  ASSERT_TRUE(scene) << scene.error();
  const std::vector<std::string> expected = {"1", "AV", "22", "26", "21", "20"};
  EXPECT_EQ(scene->track_ids, expected);
  const std::vector<ActorBucket> buckets = {ActorBucket::kFocal,    ActorBucket::kAv,
                                            ActorBucket::kScored,   ActorBucket::kScored,
                                            ActorBucket::kUnscored, ActorBucket::kFragment};
  EXPECT_EQ(scene->buckets, buckets);
  EXPECT_EQ(scene->scored_actor_indices, (std::vector<int64_t>{0, 2, 3}));
  ASSERT_EQ(scene->dropped_tracks.size(), 5u);  // file (track id) order
  const std::vector<std::pair<std::string, DropReason>> dropped = {
      {"23", DropReason::kFutureOnly},
      {"24", DropReason::kNotObservedAtNow},
      {"25", DropReason::kFarFromMap},
      {"27", DropReason::kFarFromMap},
      {"28", DropReason::kNoBucket}};
  for (size_t i = 0; i < dropped.size(); ++i) {
    EXPECT_EQ(scene->dropped_tracks[i].track_id, dropped[i].first);
    EXPECT_EQ(scene->dropped_tracks[i].reason, dropped[i].second) << dropped[i].first;
  }
  EXPECT_EQ(scene->num_parquet_tracks, 11);
  // The late-starting fragment: leading steps padded with its first state, flags 0.
  const int a = actor_index(*scene, "20");
  EXPECT_EQ(scene->has_flags[a * 110 + 39], 0);
  EXPECT_EQ(scene->has_flags[a * 110 + 40], 1);
  EXPECT_EQ(scene->raw_pos_W[(a * 110 + 0) * 2], scene->raw_pos_W[(a * 110 + 40) * 2]);
}

TEST(SimplScene, FarFromMapUsesTheFirst50RecordedStatesUnlessFixed) {
  // A fragment that starts late far from the map and drives onto it in the future: the first 50
  // recorded states (t = 40..89) reach the lane, so the reference keeps it (quirk 8B.2).
  av2::Scenario scenario = base_scenario();
  av2::Track track = make_track("30", av2::TrackCategory::kTrackFragment, steps(40, 110), 5, 0);
  for (auto& state : track.states) state.y_W = state.timestep < 70 ? 60.0 : 0.5;
  scenario.tracks.push_back(track);
  auto mirrored = build_simpl_scene(scenario, default_map());
  ASSERT_TRUE(mirrored) << mirrored.error();
  EXPECT_EQ(actor_index(*mirrored, "30"), 2);
  SceneOptions fixed;
  fixed.far_filter_observed_steps_only = true;
  auto fixed_scene = build_simpl_scene(scenario, default_map(), fixed);
  ASSERT_TRUE(fixed_scene) << fixed_scene.error();
  EXPECT_EQ(actor_index(*fixed_scene, "30"), -1);
  ASSERT_EQ(fixed_scene->dropped_tracks.size(), 1u);
  EXPECT_EQ(fixed_scene->dropped_tracks[0].reason, DropReason::kFarFromMap);
}

TEST(SimplScene, MapPointIndexDecidesTheBoundaryLikeTheReference) {
  // Points exactly 20 m away are "within" (np.min(dist) > 20 is false); just beyond are not.
  const MapPointIndex index({0.0, 0.0, 1.0, 0.0}, 2, 20.0);
  const double at_20[2] = {0.0, 20.0};
  const double beyond[2] = {0.0, std::nextafter(20.0, 100.0)};
  const double far_x[2] = {-25.0, 0.0};
  EXPECT_TRUE(index.any_within(at_20, 1));
  EXPECT_FALSE(index.any_within(beyond, 1));
  EXPECT_FALSE(index.any_within(far_x, 1));
  const double two[4] = {-25.0, 0.0, 21.0, 0.0};  // the second point is within
  EXPECT_TRUE(index.any_within(two, 2));
}

TEST(SimplScene, MissingFocalOrAvAndEmptyMapAreErrors) {
  av2::Scenario no_av = base_scenario();
  no_av.tracks.erase(no_av.tracks.begin() + 1);
  auto r1 = build_simpl_scene(no_av, default_map());
  ASSERT_FALSE(r1);
  EXPECT_NE(r1.error().find("no 'AV' track"), std::string::npos) << r1.error();
  EXPECT_NE(r1.error().find("synthetic-0000"), std::string::npos);
  av2::Scenario no_focal = base_scenario();
  no_focal.focal_track_id = "999";
  auto r2 = build_simpl_scene(no_focal, default_map());
  ASSERT_FALSE(r2);
  EXPECT_NE(r2.error().find("no focal track"), std::string::npos) << r2.error();
  auto empty = av2::StaticMap::from_elements({}, {}, {}, "empty");
  ASSERT_TRUE(empty) << empty.error();
  auto r3 = build_simpl_scene(base_scenario(), *empty);
  ASSERT_FALSE(r3);
  EXPECT_NE(r3.error().find("no lane segments"), std::string::npos) << r3.error();
  SceneOptions bad;
  bad.obs_steps = 2;
  auto r4 = build_simpl_scene(base_scenario(), default_map(), bad);
  ASSERT_FALSE(r4);
  EXPECT_NE(r4.error().find("obs_steps"), std::string::npos) << r4.error();
}

TEST(SimplScene, TestSplitHasEmptyFuturesAndAutoModeDetectsIt) {
  av2::Scenario scenario = base_scenario();
  for (auto& track : scenario.tracks) {
    std::erase_if(track.states, [](const av2::ObjectState& s) { return s.timestep >= 50; });
  }
  auto scene = build_simpl_scene(scenario, default_map());
  ASSERT_TRUE(scene) << scene.error();
  EXPECT_FALSE(scene->has_future);
  EXPECT_EQ(scene->num_steps, 50);
  EXPECT_EQ(scene->num_future_steps, 0);
  EXPECT_EQ(scene->pos_A.size(), static_cast<size_t>(scene->num_actors) * 50 * 2);
  // Forcing no future on a train/val scenario ignores the future states.
  SceneOptions no_future;
  no_future.future_mode = FutureMode::kNoFuture;
  auto forced = build_simpl_scene(base_scenario(), default_map(), no_future);
  ASSERT_TRUE(forced) << forced.error();
  EXPECT_EQ(forced->num_steps, 50);
  EXPECT_EQ(forced->pos_A, scene->pos_A);
  EXPECT_EQ(forced->actor_features, scene->actor_features);
}

TEST(SimplScene, FrameConventionsHold) {
  auto scene = build_simpl_scene(base_scenario(), default_map());
  ASSERT_TRUE(scene) << scene.error();
  // The focal agent's frame is the scene frame: ctr 0, heading (1, 0); all actor-local
  // positions are 0 at the last observed step.
  EXPECT_EQ(scene->actor_ctrs_S[0], 0.0f);
  EXPECT_EQ(scene->actor_ctrs_S[1], 0.0f);
  EXPECT_EQ(scene->actor_vecs_S[0], 1.0f);
  EXPECT_EQ(scene->actor_vecs_S[1], 0.0f);
  for (int a = 0; a < scene->num_actors; ++a) {
    EXPECT_EQ(scene->pos_A[(a * 110 + 49) * 2], 0.0f);
    EXPECT_EQ(scene->ang_A[a * 110 + 49], 0.0f);
  }
  // Lane pieces: 200 m lanes -> 13 pieces each (floor(200 / 15)), 10 nodes.
  EXPECT_EQ(scene->num_lanes, 26);
  EXPECT_EQ(scene->lane_token_segment[12], 0);
  EXPECT_EQ(scene->lane_token_segment[13], 1);
  for (int l = 0; l < scene->num_lanes; ++l) {
    EXPECT_NEAR(std::hypot(scene->lane_vecs_S[2 * l], scene->lane_vecs_S[2 * l + 1]), 1.0, 1e-6);
    // Nodes of a straight lane lie on the token's x axis, equally spaced ds / 10.
    EXPECT_NEAR(scene->node_ctrs_L[(l * 10) * 2 + 1], 0.0, 1e-4);
    EXPECT_NEAR(scene->node_vecs_L[(l * 10) * 2], 200.0 / 13 / 10, 1e-4);
    const float* feature = &scene->lane_features[(l * 10) * kLaneChannels];
    EXPECT_EQ(feature[kLaneCrossLeft + kMarkCrossable], 1.0f);      // DASHED_WHITE
    EXPECT_EQ(feature[kLaneCrossRight + kMarkNotCrossable], 1.0f);  // SOLID_WHITE
    EXPECT_EQ(feature[kLaneType + kLaneTypeVehicle], 1.0f);
  }
}

TEST(SimplScene, DegenerateLanePiecesFallBackOrFail) {
  // A zero-length lane: every sample coincides (the reference divides 0 by 0 here).
  av2::LaneSegment point_lane = straight_lane(200, 5, 5, 0);
  auto map = make_map({straight_lane(100, -50, 150, 0), point_lane});
  auto scene = build_simpl_scene(base_scenario(), map);
  ASSERT_TRUE(scene) << scene.error();
  EXPECT_EQ(scene->num_degenerate_lane_tokens, 1);
  const int token = scene->num_lanes - 1;
  EXPECT_EQ(scene->lane_token_segment[token], 1);
  EXPECT_EQ(scene->lane_vecs_S[2 * token], 1.0f);  // scene +x
  EXPECT_EQ(scene->lane_vecs_S[2 * token + 1], 0.0f);
  for (const float v : scene->rpe) ASSERT_TRUE(std::isfinite(v));
  for (const float v : scene->lane_features) ASSERT_TRUE(std::isfinite(v));

  SceneOptions strict;
  strict.degenerate_lane_policy = DegenerateLanePolicy::kError;
  auto failed = build_simpl_scene(base_scenario(), map, strict);
  ASSERT_FALSE(failed);
  EXPECT_NE(failed.error().find("lane segment 200"), std::string::npos) << failed.error();
  EXPECT_NE(failed.error().find("degenerate"), std::string::npos) << failed.error();
}

TEST(SimplScene, ClosedLoopPieceFallsBackToItsFirstStepDirection) {
  // A closed square loop of 4 m sides (16 m, one piece): p10 == p0 but the piece has length.
  const double square[10][2] = {{0, 0}, {2, 0}, {4, 0}, {4, 2}, {4, 4},
                                {2, 4}, {0, 4}, {0, 2}, {0, 1}, {0, 0}};
  std::vector<double> centerline;
  for (const auto& p : square) centerline.insert(centerline.end(), {p[0], p[1]});
  const auto map = make_map({straight_lane(300, 0, 4, 0)});  // attributes only
  SimplScene scene;
  scene.scenario_id = "loop";
  const std::array<float, 2> orig = {0.0f, 0.0f};
  const std::array<float, 4> rot = {1.0f, 0.0f, 0.0f, 1.0f};
  ASSERT_TRUE(build_lane_tokens(map, centerline, orig, rot, SceneOptions{}, &scene));
  ASSERT_EQ(scene.num_lanes, 1);
  EXPECT_EQ(scene.num_degenerate_lane_tokens, 1);
  EXPECT_EQ(scene.lane_vecs_S[0], 1.0f);  // first step (0,0) -> (1.6,0) points along +x
  EXPECT_EQ(scene.lane_vecs_S[1], 0.0f);
  SceneOptions strict;
  strict.degenerate_lane_policy = DegenerateLanePolicy::kError;
  SimplScene strict_scene;
  EXPECT_FALSE(build_lane_tokens(map, centerline, orig, rot, strict, &strict_scene));
}

TEST(SimplScene, ShapelyPolylineInterpolatesLikeGeos) {
  const double xy[] = {0, 0, 3, 4, 3, 4, 6, 8};  // a zero-length middle segment
  const ShapelyPolyline line(xy, 4);
  EXPECT_EQ(line.length(), 10.0);
  EXPECT_DOUBLE_EQ(line.interpolate(-1.0)[0], 5.4);  // negative: from the end
  EXPECT_EQ(line.interpolate(0.0)[0], 0.0);
  EXPECT_EQ(line.interpolate(5.0)[0], 3.0);  // exactly at a vertex: the later segment's start
  EXPECT_EQ(line.interpolate(7.5)[1], 6.0);
  EXPECT_EQ(line.interpolate(10.0)[0], 6.0);
  EXPECT_EQ(line.interpolate(25.0)[1], 8.0);  // beyond the end: the end
}

TEST(Rpe, DiagonalSymmetriesAndClosedForm) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> pos(-80.0f, 80.0f);
  std::uniform_real_distribution<float> ang(-3.1f, 3.1f);
  const int n = 37;
  std::vector<float> ctrs(2 * n), vecs(2 * n), theta(n);
  for (int k = 0; k < n; ++k) {
    ctrs[2 * k] = pos(rng);
    ctrs[2 * k + 1] = pos(rng);
    theta[k] = ang(rng);
    vecs[2 * k] = std::cos(theta[k]);
    vecs[2 * k + 1] = std::sin(theta[k]);
  }
  std::vector<float> rpe(kRpeChannels * n * n);
  compute_rpe(ctrs, vecs, rpe.data());
  const auto at = [&](int c, int i, int j) { return rpe[(c * n + i) * n + j]; };
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(at(kRpeCosHeading, i, i), 1.0f, 1e-6);
    EXPECT_EQ(at(kRpeSinHeading, i, i), 0.0f);
    EXPECT_EQ(at(kRpeCosBearing, i, i), 0.0f);
    EXPECT_EQ(at(kRpeSinBearing, i, i), 0.0f);
    EXPECT_EQ(at(kRpeDistance, i, i), 0.0f);
    for (int j = 0; j < n; ++j) {
      EXPECT_EQ(at(kRpeDistance, i, j), at(kRpeDistance, j, i));
      EXPECT_EQ(at(kRpeSinHeading, i, j), -at(kRpeSinHeading, j, i));
      EXPECT_EQ(at(kRpeCosHeading, i, j), at(kRpeCosHeading, j, i));
      if (i == j) continue;
      const double dx = ctrs[2 * j] - ctrs[2 * i], dy = ctrs[2 * j + 1] - ctrs[2 * i + 1];
      const double phi = std::atan2(dy, dx);
      EXPECT_NEAR(at(kRpeCosHeading, i, j), std::cos(theta[i] - theta[j]), 2e-6);
      EXPECT_NEAR(at(kRpeSinHeading, i, j), std::sin(theta[i] - theta[j]), 2e-6);
      EXPECT_NEAR(at(kRpeCosBearing, i, j), std::cos(phi - theta[j]), 2e-6);
      EXPECT_NEAR(at(kRpeSinBearing, i, j), std::sin(phi - theta[j]), 2e-6);
      EXPECT_NEAR(at(kRpeDistance, i, j), std::hypot(dx, dy) / 50.0, 2e-6);
    }
  }
}

TEST(ReferenceNumerics, FmaIsCorrectlyRoundedAndTrigIsWithinTwoUlp) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1e3f, 1e3f);
  for (int i = 0; i < 200000; ++i) {
    const float a = u(rng), b = u(rng), c = u(rng) * (i % 2 ? 1e-6f : 1e3f);
    ASSERT_EQ(numerics::fma_f32(a, b, c), std::fmaf(a, b, c)) << a << " " << b << " " << c;
  }
  // Products that cancel exactly and ties that plain double rounding would get wrong.
  EXPECT_EQ(numerics::fma_f32(1.0f + 0x1p-23f, 1.0f - 0x1p-23f, -1.0f), -0x1p-46f);
  EXPECT_EQ(numerics::fma_f32(0x1.000002p0f, 0x1.000002p0f, 0x1p-48f),
            std::fmaf(0x1.000002p0f, 0x1.000002p0f, 0x1p-48f));
  const auto ulp_diff = [](float a, float b) {
    return std::abs(static_cast<int64_t>(std::bit_cast<int32_t>(a)) -
                    static_cast<int64_t>(std::bit_cast<int32_t>(b)));
  };
  for (float x = -20.0f; x <= 20.0f; x += 0.00137f) {
    const float c = numerics::np_cos_f32(x), s = numerics::np_sin_f32(x);
    const float ref_c = static_cast<float>(std::cos(static_cast<double>(x)));
    const float ref_s = static_cast<float>(std::sin(static_cast<double>(x)));
    if (std::fabs(ref_c) > 1e-3f) {
      ASSERT_LE(ulp_diff(c, ref_c), 2) << x;
    }
    if (std::fabs(ref_s) > 1e-3f) {
      ASSERT_LE(ulp_diff(s, ref_s), 2) << x;
    }
    ASSERT_EQ(numerics::np_cos_f32(-x), c);  // the flip relies on these symmetries
    ASSERT_EQ(numerics::np_sin_f32(-x), -s);
  }
  EXPECT_EQ(numerics::np_cos_f32(0.0f), 1.0f);
  EXPECT_TRUE(std::isnan(numerics::np_cos_f32(NAN)));
}

TEST(SceneOptions, ValidateNamesTheFieldAndHashTracksEveryField) {
  SceneOptions options;
  EXPECT_TRUE(options.validate());
  options.lane_segment_length_m = 0.0;
  const Status status = options.validate();
  ASSERT_FALSE(status);
  EXPECT_NE(status.message().find("lane_segment_length_m"), std::string::npos);
  const uint64_t base = SceneOptions{}.hash();
  EXPECT_EQ(base, SceneOptions{}.hash());
  SceneOptions changed;
  changed.far_filter_observed_steps_only = true;
  EXPECT_NE(changed.hash(), base);
  changed = {};
  changed.far_from_map_dist_m = 20.5;
  EXPECT_NE(changed.hash(), base);
  changed = {};
  changed.degenerate_lane_policy = DegenerateLanePolicy::kError;
  EXPECT_NE(changed.hash(), base);
}

}  // namespace
}  // namespace jp::scene
