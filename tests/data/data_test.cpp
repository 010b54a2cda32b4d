// The data layer on synthetic scenes (no shared files): flip augmentation, collate, the cache
// format (bit-exact round trip, stale versions and options, truncation, missing manifest).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstring>
#include <fstream>

#include "jp/core/file_util.h"
#include "jp/data/batch_loader.h"
#include "jp/data/collate.h"
#include "jp/data/flip_augmentation.h"
#include "jp/data/scene_cache.h"
#include "jp/data/scene_dataset.h"
#include "jp/scene/feature_layout.h"
#include "jp/scene/rpe.h"
#include "scene/synthetic_scene.h"
#include "support/shared_dir.h"

namespace jp::data {
namespace {

namespace fs = std::filesystem;
using jp::testing::make_track;
using jp::testing::steps;
using jp::testing::straight_lane;

// A scene with curved motion, several actors, neighbours and mark types on both sides.
scene::SimplScene synthetic_scene(int variant = 0) {
  av2::Scenario scenario = jp::testing::base_scenario();
  scenario.scenario_id = "synthetic-" + std::to_string(variant);
  using C = av2::TrackCategory;
  scenario.tracks.push_back(make_track("5", C::kScoredTrack, steps(0, 110), 4, -3.5));
  scenario.tracks.push_back(make_track("6", C::kTrackFragment, steps(10 + variant, 70), -20, 3.5,
                                       av2::ObjectType::kPedestrian));
  for (auto& track : scenario.tracks) {
    for (auto& state : track.states) {
      state.heading_W += 0.3 * std::sin(0.05 * state.timestep + variant);
      state.y_W += 0.5 * std::sin(0.1 * state.timestep);
    }
  }
  auto lane_a = straight_lane(100, -50, 150, 0);
  lane_a.left_neighbor_id = 101;
  auto lane_b = straight_lane(101, -50, 150, 3.5);
  lane_b.right_neighbor_id = 100;
  lane_b.left_mark_type = av2::LaneMarkType::kSolidYellow;
  lane_b.right_mark_type = av2::LaneMarkType::kNone;
  auto lane_c = straight_lane(102, 20, 40, -3.5, 5);
  lane_c.is_intersection = true;
  lane_c.lane_type = av2::LaneType::kBike;
  auto map = jp::testing::make_map({lane_a, lane_b, lane_c});
  auto scene = scene::build_simpl_scene(scenario, map);
  if (!scene) throw std::runtime_error(scene.error());
  return std::move(scene).value();
}

bool bitwise_equal(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.scalar_type() != b.scalar_type() || a.sizes() != b.sizes()) return false;
  const torch::Tensor ca = a.contiguous(), cb = b.contiguous();
  return std::memcmp(ca.data_ptr(), cb.data_ptr(), ca.numel() * ca.element_size()) == 0;
}

#define JP_FOR_EACH_TENSOR(X)                                                            \
  X(orig)                                                                                \
  X(rot) X(actor_ctrs) X(actor_vecs) X(lane_ctrs) X(lane_vecs) X(actors) X(lanes)         \
      X(pos_fut) X(ang_fut) X(vel_fut) X(pad_fut) X(train_mask) X(yaw_loss_mask)         \
          X(lane_token_segment)

void expect_bitwise_equal(const SceneTensors& a, const SceneTensors& b) {
  EXPECT_EQ(a.scenario_id, b.scenario_id);
  EXPECT_EQ(a.city, b.city);
  EXPECT_EQ(a.has_future, b.has_future);
  EXPECT_EQ(a.track_ids, b.track_ids);
  EXPECT_EQ(a.buckets, b.buckets);
  EXPECT_EQ(a.categories, b.categories);
  EXPECT_EQ(a.object_types, b.object_types);
  EXPECT_EQ(a.scored_actor_indices, b.scored_actor_indices);
#define JP_EXPECT_FIELD(name) EXPECT_TRUE(bitwise_equal(a.name, b.name)) << #name;
  JP_FOR_EACH_TENSOR(JP_EXPECT_FIELD)
#undef JP_EXPECT_FIELD
}

void expect_value_equal(const SceneTensors& a, const SceneTensors& b) {
#define JP_EXPECT_FIELD(name) EXPECT_TRUE(torch::equal(a.name, b.name)) << #name;
  JP_FOR_EACH_TENSOR(JP_EXPECT_FIELD)
#undef JP_EXPECT_FIELD
}

// The reference's order: flip the stored arrays (data_augmentation), then derive the inputs.
scene::SimplScene reference_flip(scene::SimplScene s) {
  for (size_t k = 1; k < s.pos_A.size(); k += 2) s.pos_A[k] *= -1.0f;
  for (auto& v : s.ang_A) v *= -1.0f;
  for (size_t k = 1; k < s.vel_A.size(); k += 2) s.vel_A[k] *= -1.0f;
  for (size_t k = 1; k < s.actor_ctrs_S.size(); k += 2) s.actor_ctrs_S[k] *= -1.0f;
  for (size_t k = 1; k < s.actor_vecs_S.size(); k += 2) s.actor_vecs_S[k] *= -1.0f;
  for (size_t k = 1; k < s.lane_ctrs_S.size(); k += 2) s.lane_ctrs_S[k] *= -1.0f;
  for (size_t k = 1; k < s.lane_vecs_S.size(); k += 2) s.lane_vecs_S[k] *= -1.0f;
  for (size_t k = 1; k < s.node_ctrs_L.size(); k += 2) s.node_ctrs_L[k] *= -1.0f;
  for (size_t k = 1; k < s.node_vecs_L.size(); k += 2) s.node_vecs_L[k] *= -1.0f;
  std::swap(s.has_left, s.has_right);
  scene::derive_model_inputs(&s);
  return s;
}

TEST(FlipAugmentation, MatchesTheReferenceOrderAndIsAnInvolution) {
  const scene::SimplScene scene = synthetic_scene();
  const SceneTensors original = to_scene_tensors(scene);
  const SceneTensors flipped = flip_vertical(original);
  // Same values as flipping the stored arrays and deriving everything again (incl. the RPE).
  expect_value_equal(flipped, to_scene_tensors(reference_flip(scene)));
  // Twice = identity, bit for bit, on every field.
  expect_bitwise_equal(flip_vertical(flipped), original);
  // The RPE collate derives from the flipped geometry (as the reference, which flips before
  // deriving its inputs) is the original's with its sine channels negated: the same values (a
  // zero may differ in sign), and scene_rpe is compute_rpe of the flipped geometry bit for bit.
  const torch::Tensor rpe = scene_rpe(original);
  const torch::Tensor flipped_rpe = scene_rpe(flipped);
  torch::Tensor negated = rpe.clone();
  negated[scene::kRpeSinHeading].neg_();
  negated[scene::kRpeSinBearing].neg_();
  EXPECT_TRUE(torch::equal(flipped_rpe, negated));
  const torch::Tensor ctrs = torch::cat({flipped.actor_ctrs, flipped.lane_ctrs}).contiguous();
  const torch::Tensor vecs = torch::cat({flipped.actor_vecs, flipped.lane_vecs}).contiguous();
  torch::Tensor direct = torch::empty_like(flipped_rpe);
  scene::compute_rpe({ctrs.data_ptr<float>(), static_cast<size_t>(ctrs.numel())},
                     {vecs.data_ptr<float>(), static_cast<size_t>(vecs.numel())},
                     direct.data_ptr<float>());
  EXPECT_TRUE(bitwise_equal(flipped_rpe, direct));
  EXPECT_FALSE(torch::equal(flipped_rpe, rpe));
  // And the RPE of an unflipped scene is the one scene building stored, bit for bit.
  EXPECT_TRUE(bitwise_equal(
      rpe, torch::from_blob(const_cast<float*>(scene.rpe.data()),
                            {scene::kRpeChannels, original.num_tokens(), original.num_tokens()},
                            torch::kFloat32)));
  // Untouched: frames and masks; left/right neighbour flags swapped.
  EXPECT_TRUE(bitwise_equal(flipped.orig, original.orig));
  EXPECT_TRUE(bitwise_equal(flipped.rot, original.rot));
  using namespace scene;
  EXPECT_TRUE(
      torch::equal(flipped.lanes.select(2, kLaneHasLeft), original.lanes.select(2, kLaneHasRight)));
  EXPECT_FALSE(torch::equal(original.lanes.select(2, kLaneHasLeft),
                            original.lanes.select(2, kLaneHasRight)));
}

TEST(FlipAugmentation, CrossMarksStayByDefaultAndSwapWhenFixed) {
  using namespace scene;
  const SceneTensors original = to_scene_tensors(synthetic_scene());
  const auto left = [](const SceneTensors& s) {
    return s.lanes.narrow(2, kLaneCrossLeft, kNumMarkClasses);
  };
  const auto right = [](const SceneTensors& s) {
    return s.lanes.narrow(2, kLaneCrossRight, kNumMarkClasses);
  };
  ASSERT_FALSE(torch::equal(left(original), right(original)));
  const SceneTensors mirrored = flip_vertical(original);  // quirk 8B.1 mirrored
  EXPECT_TRUE(torch::equal(left(mirrored), left(original)));
  FlipOptions fixed;
  fixed.swap_cross_marks = true;
  const SceneTensors swapped = flip_vertical(original, fixed);
  EXPECT_TRUE(torch::equal(left(swapped), right(original)));
  EXPECT_TRUE(torch::equal(right(swapped), left(original)));
}

TEST(FlipAugmentation, DecisionIsDeterministicWithTheReferenceRate) {
  int flips = 0;
  for (uint64_t i = 0; i < 100000; ++i) flips += flip_decision(42, 3, i, 0.3);
  EXPECT_NEAR(flips / 100000.0, 0.3, 0.01);
  EXPECT_EQ(flip_decision(42, 3, 17, 0.3), flip_decision(42, 3, 17, 0.3));
  int differ = 0;
  for (uint64_t i = 0; i < 1000; ++i)
    differ += flip_decision(42, 3, i, 0.3) != flip_decision(42, 4, i, 0.3);
  EXPECT_GT(differ, 100);  // epochs draw fresh coins
  EXPECT_FALSE(flip_decision(1, 1, 1, 0.0));
  EXPECT_TRUE(flip_decision(1, 1, 1, 1.0));
}

TEST(Collate, ConcatenatesInSceneOrderAndOwnsItsTensors) {
  const std::vector<SceneTensors> scenes = {to_scene_tensors(synthetic_scene(0)),
                                            to_scene_tensors(synthetic_scene(1))};
  const CollatedBatch batch = collate(scenes);
  const int64_t na0 = scenes[0].num_actors(), na1 = scenes[1].num_actors();
  const int64_t nl0 = scenes[0].num_lanes();
  ASSERT_EQ(batch.inputs.batch_size(), 2);
  EXPECT_EQ(batch.inputs.num_actors, (std::vector<int64_t>{na0, na1}));
  EXPECT_EQ(batch.inputs.actors.sizes(),
            (std::vector<int64_t>{na0 + na1, scene::kActorChannels, scene::kDefaultActorSteps}));
  EXPECT_TRUE(torch::equal(batch.inputs.actors.narrow(0, na0, na1), scenes[1].actors));
  EXPECT_TRUE(torch::equal(batch.inputs.lanes.narrow(0, 0, nl0), scenes[0].lanes));
  const scene::SimplScene built1 = synthetic_scene(1);
  const int64_t n1 = scenes[1].num_tokens();
  EXPECT_TRUE(bitwise_equal(
      batch.inputs.rpe[1], torch::from_blob(const_cast<float*>(built1.rpe.data()),
                                            {scene::kRpeChannels, n1, n1}, torch::kFloat32)));
  EXPECT_EQ(batch.targets.has_fut.scalar_type(), torch::kBool);
  EXPECT_EQ(batch.targets.pos_fut.sizes(), (std::vector<int64_t>{na0 + na1, 60, 2}));
  EXPECT_TRUE(torch::equal(batch.targets.pos_fut.narrow(0, 0, na0), scenes[0].pos_fut));
  EXPECT_EQ(batch.targets.orig.sizes(), (std::vector<int64_t>{2, 2}));
  EXPECT_EQ(batch.targets.scenario_ids[1], "synthetic-1");
  const SceneBatch moved = batch.inputs.to(torch::kCPU);
  EXPECT_TRUE(torch::equal(moved.actors, batch.inputs.actors));
  EXPECT_EQ(moved.rpe.size(), 2u);
}

TEST(Collate, AScenarioWithoutAFutureGetsNoValidSteps) {
  std::vector<SceneTensors> scenes = {to_scene_tensors(synthetic_scene(0)),
                                      to_scene_tensors(synthetic_scene(1))};
  // A test-split scene: zero future steps.
  auto& test = scenes[0];
  const int64_t na = test.num_actors();
  test.pos_fut = torch::zeros({na, 0, 2});
  test.ang_fut = torch::zeros({na, 0, 2});
  test.vel_fut = torch::zeros({na, 0, 2});
  test.pad_fut = torch::zeros({na, 0}, test.pad_fut.options());
  for (int order = 0; order < 2; ++order) {
    const CollatedBatch batch = collate(scenes);
    const int64_t first = order == 0 ? 0 : scenes[0].num_actors();
    EXPECT_EQ(batch.targets.pos_fut.size(1), 60);
    EXPECT_FALSE(batch.targets.has_fut.narrow(0, first, na).any().item<bool>());
    EXPECT_EQ(batch.targets.pos_fut.narrow(0, first, na).abs().sum().item<double>(), 0.0);
    std::swap(scenes[0], scenes[1]);
  }
}

// Writes `scenes` into a fresh cache folder.
fs::path write_cache(const std::vector<scene::SimplScene>& scenes, int per_shard = 2) {
  const fs::path dir = jp::testing::make_temp_dir("jp-cache");
  auto writer = CacheWriter::create(dir, scene::SceneOptions{},
                                    static_cast<int64_t>(scenes.size()) + 1, per_shard);
  EXPECT_TRUE(writer) << writer.error();
  for (size_t i = 0; i < scenes.size(); ++i) {
    EXPECT_TRUE((*writer)->add(static_cast<int64_t>(i), encode_cache_record(scenes[i])));
  }
  EXPECT_TRUE((*writer)->skip(static_cast<int64_t>(scenes.size()), "broken-1", "bad parquet"));
  EXPECT_TRUE((*writer)->finish());
  return dir;
}

TEST(SceneCache, RoundTripIsBitExact) {
  std::vector<scene::SimplScene> scenes = {synthetic_scene(0), synthetic_scene(1),
                                           synthetic_scene(2)};
  const fs::path dir = write_cache(scenes);
  auto dataset = SceneDataset::open(dir);
  ASSERT_TRUE(dataset) << dataset.error();
  ASSERT_EQ(dataset->size(), 3);
  ASSERT_EQ(dataset->skipped().size(), 1u);
  EXPECT_EQ(dataset->skipped()[0].scenario_id, "broken-1");
  for (int64_t i = 0; i < 3; ++i) {
    auto loaded = dataset->get(i);
    ASSERT_TRUE(loaded) << loaded.error();
    expect_bitwise_equal(*loaded, to_scene_tensors(scenes[i]));
  }
  EXPECT_TRUE(fs::exists(dir / "shard_00000.jps"));
  EXPECT_TRUE(fs::exists(dir / "shard_00001.jps"));
  // Tensors keep the mapping alive after the dataset is gone.
  SceneTensors survivor = std::move(dataset->get(2)).value();
  dataset = Error{"closed"};
  expect_bitwise_equal(survivor, to_scene_tensors(scenes[2]));
  // Augmented datasets flip exactly the coins' samples, consistently across calls.
  SceneDatasetOptions augment;
  augment.augment = true;
  augment.flip.probability = 0.5;
  augment.seed = 9;
  auto augmented = SceneDataset::open(dir, augment);
  ASSERT_TRUE(augmented) << augmented.error();
  for (int64_t i = 0; i < 3; ++i) {
    const SceneTensors expected = augmented->is_flipped(i)
                                      ? flip_vertical(to_scene_tensors(scenes[i]))
                                      : to_scene_tensors(scenes[i]);
    expect_bitwise_equal(augmented->get(i).value(), expected);
  }
}

void patch_bytes(const fs::path& path, size_t offset, const void* data, size_t size) {
  std::fstream file(path, std::ios::in | std::ios::out | std::ios::binary);
  file.seekp(static_cast<std::streamoff>(offset));
  file.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
}

TEST(SceneCache, StaleVersionsAndOptionsAreRejected) {
  const fs::path dir = write_cache({synthetic_scene(0)});
  // Other scene options than the cache was written with.
  SceneDatasetOptions other;
  other.expected_scene_options = scene::SceneOptions{};
  other.expected_scene_options->far_filter_observed_steps_only = true;
  auto r1 = SceneDataset::open(dir, other);
  ASSERT_FALSE(r1);
  EXPECT_NE(r1.error().find("stale cache"), std::string::npos) << r1.error();
  EXPECT_NE(r1.error().find("far_filter_observed_steps_only=1"), std::string::npos) << r1.error();
  // A shard of another format version (bytes 8..11 of the header).
  const uint32_t old_version = kCacheFormatVersion + 7;
  patch_bytes(dir / "shard_00000.jps", 8, &old_version, 4);
  auto r2 = SceneDataset::open(dir);
  ASSERT_FALSE(r2);
  EXPECT_NE(r2.error().find("shard_00000.jps"), std::string::npos) << r2.error();
  EXPECT_NE(r2.error().find("format version " + std::to_string(old_version)), std::string::npos)
      << r2.error();
  EXPECT_NE(r2.error().find("stale cache"), std::string::npos) << r2.error();
  // A manifest of another format version.
  const fs::path manifest = dir / kCacheManifestName;
  std::string text;
  {
    std::ifstream in(manifest);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::string current = "\"format_version\": " + std::to_string(kCacheFormatVersion);
  const auto at = text.find(current);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 19, "\"format_version\": 0");
  std::ofstream(manifest) << text;
  auto r3 = SceneDataset::open(dir);
  ASSERT_FALSE(r3);
  EXPECT_NE(r3.error().find("manifest.json: cache format version 0"), std::string::npos)
      << r3.error();
}

TEST(SceneCache, TruncatedShardAndMissingManifestAreNamed) {
  const fs::path dir = write_cache({synthetic_scene(0), synthetic_scene(1)});
  const fs::path shard = dir / "shard_00000.jps";
  fs::resize_file(shard, fs::file_size(shard) - 100);
  auto r1 = SceneDataset::open(dir);
  ASSERT_FALSE(r1);
  EXPECT_NE(r1.error().find(shard.string() + ": truncated"), std::string::npos) << r1.error();
  fs::resize_file(shard, 10);
  auto r2 = CacheShard::open(shard, std::nullopt);
  ASSERT_FALSE(r2);
  EXPECT_NE(r2.error().find("shorter than the 64-byte shard header"), std::string::npos)
      << r2.error();
  fs::remove(dir / kCacheManifestName);
  auto r3 = SceneDataset::open(dir);
  ASSERT_FALSE(r3);
  EXPECT_NE(r3.error().find("manifest.json: missing"), std::string::npos) << r3.error();
}

TEST(SceneCache, CorruptRecordsAreErrorsNotCrashes) {
  const scene::SimplScene scene = synthetic_scene(0);
  std::vector<uint8_t> bytes = encode_cache_record(scene);
  // The structural checks, with the checksum off (it would catch each of these first).
  const auto decode = [](const std::vector<uint8_t>& data, size_t size, int64_t record) {
    return decode_cache_record({data.data(), size}, "rec", record, /*verify=*/false);
  };
  auto ok = decode(bytes, bytes.size(), 0);
  ASSERT_TRUE(ok) << ok.error();
  expect_bitwise_equal(*ok, to_scene_tensors(scene));
  auto short_record = decode(bytes, bytes.size() - 64, 1);
  ASSERT_FALSE(short_record);
  EXPECT_NE(short_record.error().find("rec: record 1: record size"), std::string::npos)
      << short_record.error();
  std::vector<uint8_t> bad = bytes;
  const int32_t huge_actors = 1 << 25;
  std::memcpy(bad.data() + 16, &huge_actors, 4);
  EXPECT_FALSE(decode(bad, bad.size(), 2));
  // The compressed frame: damaged, or holding other sizes than the header's.
  bad = bytes;
  bad.resize(bad.size() - 8);  // a frame cut short, its header's size adjusted to match
  const uint64_t stored_bytes = bad.size();
  std::memcpy(bad.data() + 56, &stored_bytes, 8);
  auto r3 = decode(bad, bad.size(), 3);
  ASSERT_FALSE(r3);
  EXPECT_NE(r3.error().find("rec: record 3: corrupt compressed data"), std::string::npos)
      << r3.error();
  bad = bytes;
  uint32_t meta_bytes = 0;
  std::memcpy(&meta_bytes, bad.data() + 4, 4);
  meta_bytes += 64;  // a layout 64 bytes longer than the frame holds
  std::memcpy(bad.data() + 4, &meta_bytes, 4);
  uint64_t record_bytes = 0;
  std::memcpy(&record_bytes, bad.data() + 8, 8);
  record_bytes += 64;
  std::memcpy(bad.data() + 8, &record_bytes, 8);
  auto r4 = decode(bad, bad.size(), 4);
  ASSERT_FALSE(r4);
  EXPECT_NE(r4.error().find("compressed data does not hold the record"), std::string::npos)
      << r4.error();
}

// Every record carries a checksum: one flipped bit anywhere in it (header fields, meta data,
// any array: a mantissa bit that would train on silently, an exponent bit that ends in NaN) is
// an error naming the record, never a decoded scene.
TEST(SceneCache, ChecksumCatchesEveryFlippedBit) {
  const std::vector<uint8_t> bytes = encode_cache_record(synthetic_scene(0));
  ASSERT_TRUE(verify_cache_record(bytes.data(), bytes.size()));
  const auto decode = [](const std::vector<uint8_t>& data) {
    return decode_cache_record(data, "rec", 7);
  };
  int checked = 0;
  for (size_t at = 0; at < bytes.size(); at += std::max<size_t>(1, bytes.size() / 997)) {
    for (const int bit : {0, 5, 7}) {
      std::vector<uint8_t> flipped = bytes;
      flipped[at] ^= static_cast<uint8_t>(1u << bit);
      EXPECT_FALSE(verify_cache_record(flipped.data(), flipped.size())) << at << ":" << bit;
      auto decoded = decode(flipped);
      EXPECT_FALSE(decoded) << "byte " << at << " bit " << bit;
      if (!decoded) {
        EXPECT_EQ(decoded.error().find("rec: record 7: "), 0u) << decoded.error();
      }
      ++checked;
    }
  }
  // Every bit of the 64-byte header too (its reserved bytes and the checksum itself included).
  for (size_t at = 0; at < 64; ++at) {
    for (int bit = 0; bit < 8; ++bit) {
      std::vector<uint8_t> flipped = bytes;
      flipped[at] ^= static_cast<uint8_t>(1u << bit);
      EXPECT_FALSE(verify_cache_record(flipped.data(), flipped.size())) << at << ":" << bit;
      ++checked;
    }
  }
  EXPECT_GT(checked, 2500);
  auto intact = decode(bytes);
  ASSERT_TRUE(intact) << intact.error();
}

TEST(SceneCache, AFlippedBitInAShardFailsEveryReadOfThatRecord) {
  const fs::path dir = write_cache({synthetic_scene(0), synthetic_scene(1)});
  const fs::path shard = dir / "shard_00000.jps";
  std::vector<uint8_t> bytes = jp::read_file_bytes(shard).value();
  bytes[bytes.size() - 200] ^= 0x10;  // inside the last record's compressed arrays
  ASSERT_TRUE(jp::write_file_atomic(shard, bytes));
  auto dataset = SceneDataset::open(dir);
  ASSERT_TRUE(dataset) << dataset.error();
  EXPECT_TRUE(dataset->get(0));
  for (int attempt = 0; attempt < 2; ++attempt) {  // not marked verified after a failure
    auto bad = dataset->get(1);
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().find(shard.string() + ": record 1: checksum mismatch"), std::string::npos)
        << bad.error();
  }
}

LoaderOptions loader_options(int workers, int prefetch) {
  LoaderOptions options;
  options.workers = workers;
  options.prefetch = prefetch;
  return options;
}

// The loader hands out exactly the batches the dataset collates, in order, whatever the number of
// workers, with at most workers x prefetch batches held; an unreadable batch is an error in its
// place and the following batches still come.
TEST(BatchLoader, SameBatchesInOrderForAnyWorkerCountWithBoundedMemory) {
  std::vector<scene::SimplScene> scenes;
  for (int i = 0; i < 9; ++i) scenes.push_back(synthetic_scene(i));
  const fs::path dir = write_cache(scenes, /*per_shard=*/4);
  SceneDatasetOptions augment;
  augment.augment = true;
  augment.flip.probability = 0.5;
  augment.seed = 3;
  auto dataset = SceneDataset::open(dir, augment);
  ASSERT_TRUE(dataset) << dataset.error();
  dataset->set_epoch(2);
  const std::vector<std::vector<int64_t>> batches = {{0, 1}, {8, 2, 5}, {3}, {4, 6, 7}, {1, 8},
                                                     {0},    {2, 3},    {5, 4}, {7, 6}, {8}};
  for (const int workers : {0, 1, 3}) {
    SCOPED_TRACE("workers " + std::to_string(workers));
    BatchLoader loader(*dataset, batches, loader_options(workers, 2));
    ASSERT_EQ(loader.size(), 10);
    for (size_t k = 0; k < batches.size(); ++k) {
      auto got = loader.next();
      ASSERT_TRUE(got) << got.error();
      auto expected = dataset->collate_with_targets(batches[k]);
      ASSERT_TRUE(expected);
      EXPECT_EQ(got->targets.scenario_ids, expected->targets.scenario_ids);
      EXPECT_TRUE(bitwise_equal(got->inputs.actors, expected->inputs.actors));
      EXPECT_TRUE(bitwise_equal(got->inputs.lanes, expected->inputs.lanes));
      ASSERT_EQ(got->inputs.rpe.size(), expected->inputs.rpe.size());
      for (size_t b = 0; b < got->inputs.rpe.size(); ++b) {
        EXPECT_TRUE(bitwise_equal(got->inputs.rpe[b], expected->inputs.rpe[b]));
      }
      EXPECT_TRUE(bitwise_equal(got->targets.pos_fut, expected->targets.pos_fut));
      EXPECT_TRUE(bitwise_equal(got->targets.actor_vecs, expected->targets.actor_vecs));
    }
    EXPECT_EQ(loader.remaining(), 0);
    EXPECT_GE(loader.peak_in_flight(), 1);
    EXPECT_LE(loader.peak_in_flight(), std::max(1, workers * 2));
  }
  // Stopping early (an interrupted epoch) joins the workers without taking every batch.
  {
    BatchLoader loader(*dataset, batches, loader_options(2, 1));
    EXPECT_TRUE(loader.next());
  }
  // A corrupt record: its batch is the error naming shard and record, the next batch is fine.
  const fs::path shard = dir / "shard_00001.jps";
  std::vector<uint8_t> bytes = jp::read_file_bytes(shard).value();
  bytes[bytes.size() - 100] ^= 0x10;  // inside the shard's last record (scene 7)
  ASSERT_TRUE(jp::write_file_atomic(shard, bytes));
  auto damaged = SceneDataset::open(dir);
  ASSERT_TRUE(damaged) << damaged.error();
  for (const int workers : {0, 2}) {
    BatchLoader loader(*damaged, {{0, 1}, {6, 7}, {2}}, loader_options(workers, 2));
    EXPECT_TRUE(loader.next());
    auto bad = loader.next();
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().find("shard_00001.jps: record 3: checksum mismatch"), std::string::npos)
        << bad.error();
    EXPECT_TRUE(loader.next());
  }
}

}  // namespace
}  // namespace jp::data
