// Golden test: for every shared scenario (train/val and test split), every preprocessing array of
// build_simpl_scene against the reference's outputs (../shared/golden/scenes/<id>.pt) at 1e-5,
// and the actor order, track ids, categories and dropped tracks against <id>.json.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "jp/av2/dataset.h"
#include "jp/scene/simpl_scene.h"
#include "scene/golden_scene.h"
#include "support/shared_dir.h"

namespace jp::scene {
namespace {

using jp::testing::compare_to_golden;

// Steps [t0, t1) of a [N, T, C] buffer, as a [N, t1 - t0, C] buffer.
template <typename V>
V slice_steps(const V& buffer, int n, int num_steps, int channels, int t0, int t1) {
  V out;
  out.reserve(static_cast<size_t>(n) * (t1 - t0) * channels);
  for (int a = 0; a < n; ++a) {
    const auto begin = buffer.begin() + (static_cast<size_t>(a) * num_steps + t0) * channels;
    out.insert(out.end(), begin, begin + static_cast<size_t>(t1 - t0) * channels);
  }
  return out;
}

Expected<av2::LoadedScenario> load_dir(const std::filesystem::path& dir) {
  JP_ASSIGN_OR_RETURN(av2::DatasetIndex index, av2::discover_dataset(dir));
  if (index.scenarios.size() != 1) return Error{dir.string() + ": expected one scenario"};
  return av2::load_scenario(index.scenarios[0]);
}

void check_scene_against_golden(const SimplScene& s, const jp::testing::GoldenScene& g) {
  const int na = s.num_actors, nl = s.num_lanes, T = s.num_steps, P = s.lane_nodes;
  const int obs = s.obs_steps, F = s.num_future_steps, H = s.num_history_steps;
  const int n = s.num_tokens();
  // ---- json: order, ids, categories, drops ----
  const auto& json = g.json;
  EXPECT_EQ(s.track_ids, json.at("track_ids").get<std::vector<std::string>>());
  std::vector<std::string> buckets;
  for (const auto b : s.buckets) buckets.emplace_back(to_string(b));
  EXPECT_EQ(buckets, json.at("trajs_cat").get<std::vector<std::string>>());
  std::vector<int> categories;
  for (const auto c : s.categories) categories.push_back(static_cast<int>(c));
  EXPECT_EQ(categories, json.at("object_category").get<std::vector<int>>());
  EXPECT_EQ(s.scored_actor_indices, json.at("scored_actor_indices").get<std::vector<int64_t>>());
  EXPECT_EQ(s.num_parquet_tracks, json.at("n_tracks_in_parquet").get<int>());
  EXPECT_EQ(na, json.at("n_actors").get<int>());
  EXPECT_EQ(nl, json.at("n_lanes").get<int>());
  EXPECT_EQ(static_cast<int>(s.map_lane_ids.size()), json.at("n_lane_segments").get<int>());
  EXPECT_EQ(s.has_future, json.at("preprocess_mode").get<std::string>() != "test");
  std::map<std::string, std::vector<std::string>> dropped;
  for (const auto& d : s.dropped_tracks)
    dropped[std::string(to_string(d.reason))].push_back(d.track_id);
  const auto& golden_dropped = json.at("dropped_tracks_harness_derived");
  for (const auto& [reason, ids] : golden_dropped.items()) {
    EXPECT_EQ(dropped[reason], ids.get<std::vector<std::string>>()) << "dropped: " << reason;
  }
  EXPECT_TRUE(dropped["no_bucket"].empty());
  EXPECT_EQ(s.num_degenerate_lane_tokens, 0);

  // ---- stage 1a/1b: preprocessing pickle ----
  compare_to_golden(g, "raw_trajs_pos", s.raw_pos_W, {na, T, 2});
  compare_to_golden(g, "raw_trajs_ang", s.raw_ang_W, {na, T});
  compare_to_golden(g, "raw_trajs_vel", s.raw_vel_W, {na, T, 2});
  compare_to_golden(g, "orig", std::vector<float>(s.orig_W.begin(), s.orig_W.end()), {2});
  compare_to_golden(g, "rot", std::vector<float>(s.rot_W.begin(), s.rot_W.end()), {2, 2});
  compare_to_golden(g, "trajs_pos", s.pos_A, {na, T, 2});
  compare_to_golden(g, "trajs_ang", s.ang_A, {na, T});
  compare_to_golden(g, "trajs_vel", s.vel_A, {na, T, 2});
  compare_to_golden(g, "trajs_ctrs", s.actor_ctrs_S, {na, 2});
  compare_to_golden(g, "trajs_vecs", s.actor_vecs_S, {na, 2});
  compare_to_golden(g, "trajs_type", s.actor_type, {na, T, kNumActorTypes}, 0.0);
  compare_to_golden(g, "has_flags", s.has_flags, {na, T}, 0.0);
  compare_to_golden(g, "node_ctrs", s.node_ctrs_L, {nl, P, 2});
  compare_to_golden(g, "node_vecs", s.node_vecs_L, {nl, P, 2});
  compare_to_golden(g, "lane_ctrs", s.lane_ctrs_S, {nl, 2});
  compare_to_golden(g, "lane_vecs", s.lane_vecs_S, {nl, 2});
  compare_to_golden(g, "lane_type", s.lane_type, {nl, P, kNumLaneTypes}, 0.0);
  compare_to_golden(g, "intersect", s.intersect, {nl, P}, 0.0);
  compare_to_golden(g, "cross_left", s.cross_left, {nl, P, kNumMarkClasses}, 0.0);
  compare_to_golden(g, "cross_right", s.cross_right, {nl, P, kNumMarkClasses}, 0.0);
  compare_to_golden(g, "left", s.has_left, {nl, P}, 0.0);
  compare_to_golden(g, "right", s.has_right, {nl, P}, 0.0);
  EXPECT_EQ(g.at("num_nodes").item<int64_t>(), static_cast<int64_t>(nl) * P);
  EXPECT_EQ(g.at("num_lanes").item<int64_t>(), nl);
  compare_to_golden(g, "map_lane_ids", s.map_lane_ids,
                    {static_cast<int64_t>(s.map_lane_ids.size())}, 0.0);
  compare_to_golden(g, "lane_token_segment", s.lane_token_segment, {nl}, 0.0);

  // ---- stage 2: dataset __getitem__ ----
  compare_to_golden(g, "TRAJS_POS_OBS", slice_steps(s.pos_A, na, T, 2, 0, obs), {na, obs, 2});
  compare_to_golden(g, "TRAJS_ANG_OBS", slice_steps(s.ang_cs_A, na, T, 2, 0, obs), {na, obs, 2});
  compare_to_golden(g, "TRAJS_VEL_OBS", slice_steps(s.vel_A, na, T, 2, 0, obs), {na, obs, 2});
  compare_to_golden(g, "TRAJS_TYPE", slice_steps(s.actor_type, na, T, kNumActorTypes, 0, obs),
                    {na, obs, kNumActorTypes}, 0.0);
  compare_to_golden(g, "PAD_OBS", slice_steps(s.has_flags, na, T, 1, 0, obs), {na, obs}, 0.0);
  compare_to_golden(g, "TRAJS_POS_FUT", slice_steps(s.pos_A, na, T, 2, obs, T), {na, F, 2});
  compare_to_golden(g, "TRAJS_ANG_FUT", slice_steps(s.ang_cs_A, na, T, 2, obs, T), {na, F, 2});
  compare_to_golden(g, "TRAJS_VEL_FUT", slice_steps(s.vel_A, na, T, 2, obs, T), {na, F, 2});
  compare_to_golden(g, "PAD_FUT", slice_steps(s.has_flags, na, T, 1, obs, T), {na, F}, 0.0);
  compare_to_golden(g, "TRAJS_CTRS", s.actor_ctrs_S, {na, 2});
  compare_to_golden(g, "TRAJS_VECS", s.actor_vecs_S, {na, 2});
  compare_to_golden(g, "TRAIN_MASK", s.train_mask, {na}, 0.0);
  compare_to_golden(g, "YAW_LOSS_MASK", s.yaw_loss_mask, {na}, 0.0);
  compare_to_golden(g, "RPE", s.rpe, {kRpeChannels, n, n});

  // ---- stage 3: collate ----
  compare_to_golden(g, "ACTORS", s.actor_features, {na, kActorChannels, H});
  compare_to_golden(g, "LANES", s.lane_features, {nl, P, kLaneChannels});
  std::vector<int64_t> actor_idcs(na), lane_idcs(nl);
  for (int a = 0; a < na; ++a) actor_idcs[a] = a;
  for (int l = 0; l < nl; ++l) lane_idcs[l] = l;
  compare_to_golden(g, "ACTOR_IDCS", actor_idcs, {na}, 0.0);
  compare_to_golden(g, "LANE_IDCS", lane_idcs, {nl}, 0.0);
  compare_to_golden(g, "scored_actor_indices", s.scored_actor_indices,
                    {static_cast<int64_t>(s.scored_actor_indices.size())}, 0.0);
}

TEST(SimplSceneGolden, EveryArrayOfEverySharedScenarioMatchesTheReference) {
  JP_REQUIRE_SHARED();
  const auto dirs = jp::testing::shared_scenario_dirs();
  ASSERT_FALSE(dirs.empty());
  int compared = 0;
  bool saw_test_split = false;
  for (const auto& dir : dirs) {
    const std::string id = dir.filename().string();
    SCOPED_TRACE(id);
    const auto golden = jp::testing::load_golden_scene(id);
    ASSERT_TRUE(golden.has_value()) << "no golden files for " << id;
    auto loaded = load_dir(dir);
    ASSERT_TRUE(loaded) << loaded.error();
    auto scene = build_simpl_scene(loaded->scenario, loaded->map);
    ASSERT_TRUE(scene) << scene.error();
    check_scene_against_golden(*scene, *golden);
    saw_test_split |= !scene->has_future;
    ++compared;
  }
  EXPECT_TRUE(saw_test_split) << "the shared set should include the test-split scenario";
  std::printf("compared %d scenarios against the golden reference\n", compared);
  jp::testing::print_comparison_log();
}

}  // namespace
}  // namespace jp::scene
