// Golden tests of the data layer on every shared scenario: the .pt export read back with
// torch::pickle_load, and the cache -> SceneDataset -> collate path, against the reference's
// tensors (../shared/golden/scenes/<id>.pt) at 1e-5, plus the export json against <id>.json.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "jp/av2/dataset.h"
#include "jp/data/pt_export.h"
#include "jp/data/scene_cache.h"
#include "jp/data/scene_dataset.h"
#include "scene/golden_scene.h"
#include "support/shared_dir.h"

namespace jp::data {
namespace {

struct Loaded {
  std::string id;
  scene::SimplScene scene;
  jp::testing::GoldenScene golden;
};

std::vector<Loaded> load_all() {
  std::vector<Loaded> out;
  for (const auto& dir : jp::testing::shared_scenario_dirs()) {
    auto index = av2::discover_dataset(dir);
    EXPECT_TRUE(index) << index.error();
    if (!index || index->scenarios.size() != 1) continue;
    auto loaded = av2::load_scenario(index->scenarios[0]);
    EXPECT_TRUE(loaded) << loaded.error();
    if (!loaded) continue;
    auto scene = scene::build_simpl_scene(loaded->scenario, loaded->map);
    EXPECT_TRUE(scene) << scene.error();
    auto golden = jp::testing::load_golden_scene(dir.filename().string());
    EXPECT_TRUE(golden.has_value()) << dir;
    if (!scene || !golden) continue;
    out.push_back({dir.filename().string(), std::move(scene).value(), std::move(*golden)});
  }
  return out;
}

void expect_close(const std::string& key, const torch::Tensor& golden, const torch::Tensor& ours,
                  double tolerance = 1e-5) {
  ASSERT_TRUE(ours.defined()) << key;
  const torch::Tensor o = ours.contiguous();
  EXPECT_EQ(o.scalar_type(), golden.scalar_type()) << key << ": dtype";
  if (golden.scalar_type() == torch::kFloat32) {
    jp::testing::compare_to_golden(key, golden, o.data_ptr<float>(), o.numel(), o.sizes().vec(),
                                   tolerance);
  } else {
    const torch::Tensor as_double = o.to(torch::kFloat64);
    jp::testing::compare_to_golden(key, golden, as_double.data_ptr<double>(), o.numel(),
                                   o.sizes().vec(), 0.0);
  }
}

TEST(DataGolden, ExportedPtHasEveryGoldenKeyAndMatches) {
  JP_REQUIRE_SHARED();
  const auto out_dir = jp::testing::make_temp_dir("jp-export");
  int files = 0, keys = 0;
  for (const Loaded& item : load_all()) {
    SCOPED_TRACE(item.id);
    ASSERT_TRUE(export_scene_files(item.scene, out_dir));
    std::ifstream pt(out_dir / (item.id + ".pt"), std::ios::binary);
    std::vector<char> bytes((std::istreambuf_iterator<char>(pt)), std::istreambuf_iterator<char>());
    const auto dict = torch::pickle_load(bytes).toGenericDict();
    for (const auto& entry : dict) {
      const std::string key = entry.key().toStringRef();
      ASSERT_TRUE(item.golden.tensors.count(key)) << "exported key not in the golden file: " << key;
      expect_close("pt:" + key, item.golden.at(key), entry.value().toTensor());
      ++keys;
    }
    EXPECT_GE(dict.size(), 45u);
    // The json carries the golden ids, categories and drops.
    std::ifstream js(out_dir / (item.id + ".json"));
    const auto json = nlohmann::json::parse(js);
    for (const char* key :
         {"scenario_id", "city", "focal_track_id", "n_actors", "n_lanes", "n_lane_segments",
          "n_tokens", "track_ids", "trajs_cat", "object_category", "object_type",
          "scored_actor_indices", "scored_track_ids", "n_tracks_in_parquet", "split"}) {
      EXPECT_EQ(json.at(key), item.golden.json.at(key)) << key;
    }
    EXPECT_EQ(json.at("dropped_tracks"), item.golden.json.at("dropped_tracks_harness_derived"));
    ++files;
  }
  EXPECT_EQ(files, static_cast<int>(jp::testing::shared_scenario_dirs().size()));
  std::printf("exported and compared %d scenes, %d tensors\n", files, keys);
}

TEST(DataGolden, CacheDatasetAndCollateReproduceTheReferenceTensors) {
  JP_REQUIRE_SHARED();
  const std::vector<Loaded> items = load_all();
  ASSERT_FALSE(items.empty());
  const auto cache_dir = jp::testing::make_temp_dir("jp-cache");
  auto writer = CacheWriter::create(cache_dir, scene::SceneOptions{},
                                    static_cast<int64_t>(items.size()), /*scenes_per_shard=*/3);
  ASSERT_TRUE(writer) << writer.error();
  // Offered out of order, as worker threads would.
  for (int64_t i = static_cast<int64_t>(items.size()) - 1; i >= 0; --i) {
    ASSERT_TRUE((*writer)->add(i, encode_cache_record(items[i].scene)));
  }
  ASSERT_TRUE((*writer)->finish());
  auto dataset = SceneDataset::open(cache_dir);
  ASSERT_TRUE(dataset) << dataset.error();
  ASSERT_EQ(dataset->size(), static_cast<int64_t>(items.size()));

  std::vector<int64_t> with_future;
  for (int64_t i = 0; i < dataset->size(); ++i) {
    const auto& g = items[i].golden;
    SCOPED_TRACE(items[i].id);
    auto scene = dataset->get(i);
    ASSERT_TRUE(scene) << scene.error();
    EXPECT_EQ(scene->scenario_id, items[i].id);
    EXPECT_EQ(scene->track_ids, g.json.at("track_ids").get<std::vector<std::string>>());
    EXPECT_EQ(scene->scored_actor_indices,
              g.json.at("scored_actor_indices").get<std::vector<int64_t>>());
    expect_close("cache:orig", g.at("orig"), scene->orig);
    expect_close("cache:rot", g.at("rot"), scene->rot);
    expect_close("cache:TRAJS_CTRS", g.at("TRAJS_CTRS"), scene->actor_ctrs);
    expect_close("cache:TRAJS_VECS", g.at("TRAJS_VECS"), scene->actor_vecs);
    expect_close("cache:lane_ctrs", g.at("lane_ctrs"), scene->lane_ctrs);
    expect_close("cache:lane_vecs", g.at("lane_vecs"), scene->lane_vecs);
    expect_close("cache:ACTORS", g.at("ACTORS"), scene->actors);
    expect_close("cache:LANES", g.at("LANES"), scene->lanes);
    expect_close("cache:RPE", g.at("RPE"), scene_rpe(*scene));
    expect_close("cache:TRAJS_POS_FUT", g.at("TRAJS_POS_FUT"), scene->pos_fut);
    expect_close("cache:TRAJS_ANG_FUT", g.at("TRAJS_ANG_FUT"), scene->ang_fut);
    expect_close("cache:TRAJS_VEL_FUT", g.at("TRAJS_VEL_FUT"), scene->vel_fut);
    expect_close("cache:PAD_FUT", g.at("PAD_FUT"), scene->pad_fut);
    expect_close("cache:TRAIN_MASK", g.at("TRAIN_MASK"), scene->train_mask);
    expect_close("cache:YAW_LOSS_MASK", g.at("YAW_LOSS_MASK"), scene->yaw_loss_mask);
    expect_close("cache:lane_token_segment", g.at("lane_token_segment"), scene->lane_token_segment);
    if (scene->has_future) with_future.push_back(i);
  }

  // Collate the train/val scenes (the test split has no targets to batch with them).
  auto batch = dataset->collate_with_targets(with_future);
  ASSERT_TRUE(batch) << batch.error();
  int64_t actor_row = 0, lane_row = 0;
  for (size_t b = 0; b < with_future.size(); ++b) {
    const auto& g = items[with_future[b]].golden;
    const int64_t na = g.at("ACTORS").size(0), nl = g.at("LANES").size(0);
    EXPECT_EQ(batch->inputs.num_actors[b], na);
    EXPECT_EQ(batch->inputs.num_lanes[b], nl);
    expect_close("batch:ACTORS", g.at("ACTORS"), batch->inputs.actors.narrow(0, actor_row, na));
    expect_close("batch:LANES", g.at("LANES"), batch->inputs.lanes.narrow(0, lane_row, nl));
    expect_close("batch:RPE", g.at("RPE"), batch->inputs.rpe[b]);
    expect_close("batch:TRAJS_POS_FUT", g.at("TRAJS_POS_FUT"),
                 batch->targets.pos_fut.narrow(0, actor_row, na));
    expect_close("batch:TRAJS_ANG_FUT", g.at("TRAJS_ANG_FUT"),
                 batch->targets.ang_fut.narrow(0, actor_row, na));
    EXPECT_TRUE(
        torch::equal(batch->targets.has_fut.narrow(0, actor_row, na), g.at("PAD_FUT").ne(0)));
    EXPECT_TRUE(
        torch::equal(batch->targets.yaw_loss_mask.narrow(0, actor_row, na), g.at("YAW_LOSS_MASK")));
    expect_close("batch:TRAJS_CTRS", g.at("TRAJS_CTRS"),
                 batch->targets.actor_ctrs.narrow(0, actor_row, na));
    expect_close("batch:orig", g.at("orig"), batch->targets.orig[b]);
    expect_close("batch:rot", g.at("rot"), batch->targets.rot[b]);
    actor_row += na;
    lane_row += nl;
  }
  EXPECT_EQ(batch->inputs.actors.size(0), actor_row);
  EXPECT_EQ(batch->targets.pos_fut.size(0), actor_row);
  jp::testing::print_comparison_log();
}

}  // namespace
}  // namespace jp::data
