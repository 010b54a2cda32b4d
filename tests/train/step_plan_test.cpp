// Step planning: which scenes, slots and ranks make a step, and the per-batch seeds.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <vector>

#include "jp/train/step_plan.h"

namespace jp::train {
namespace {

std::vector<int64_t> scene_ids(int64_t n) {
  std::vector<int64_t> ids;
  for (int64_t i = 0; i < n; ++i) ids.push_back(100 + 2 * i);  // dataset indices, not 0..n-1
  return ids;
}

TEST(StepPlan, RanksShareEachStepInSlotOrder) {
  const auto scenes = scene_ids(23);
  StepLayout layout;
  layout.batch_size = 2;
  layout.accumulate = 2;
  layout.world_size = 3;  // 12 scenes a step: 2 steps, the second with 11
  std::vector<PassPlan> plans;
  for (int rank = 0; rank < 3; ++rank) {
    layout.rank = rank;
    plans.push_back(plan_training_epoch(scenes, 7, 1, layout));
  }
  const auto order = epoch_permutation(23, 7, 1);
  for (const auto& plan : plans) {
    EXPECT_EQ(plan.num_steps, 2);
    EXPECT_EQ(plan.step_scenes, (std::vector<int64_t>{12, 11}));
    ASSERT_EQ(plan.batches.size(), plan.slots.size());
  }
  // Slot by slot over the ranks, the batches are the epoch's order cut into batch_size pieces.
  std::vector<int64_t> concatenated;
  for (int64_t step = 0; step < 2; ++step) {
    for (int64_t slot = 0; slot < 6; ++slot) {
      const auto& plan = plans[static_cast<size_t>(slot / 2)];
      for (size_t b = 0; b < plan.slots.size(); ++b) {
        if (plan.slots[b].step != step || plan.slots[b].slot != slot) continue;
        concatenated.insert(concatenated.end(), plan.batches[b].begin(), plan.batches[b].end());
      }
    }
  }
  ASSERT_EQ(concatenated.size(), 23u);
  for (size_t i = 0; i < order.size(); ++i) {
    EXPECT_EQ(concatenated[i], scenes[static_cast<size_t>(order[i])]) << i;
  }
  // The short step leaves the last slot (rank 2's second) with one scene.
  EXPECT_EQ(plans[2].batches.back().size(), 1u);
  EXPECT_EQ(plans[2].slots.back().slot, 5);
}

TEST(StepPlan, DropLastAndOneShortStep) {
  StepLayout layout;
  layout.batch_size = 4;
  layout.accumulate = 1;
  layout.drop_last = true;
  EXPECT_EQ(plan_training_epoch(scene_ids(10), 1, 0, layout).num_steps, 2);
  layout.drop_last = false;
  EXPECT_EQ(plan_training_epoch(scene_ids(10), 1, 0, layout).num_steps, 3);
  layout.drop_last = true;  // fewer scenes than a step: one short step all the same
  const auto short_plan = plan_training_epoch(scene_ids(3), 1, 0, layout);
  EXPECT_EQ(short_plan.num_steps, 1);
  EXPECT_EQ(short_plan.step_scenes, (std::vector<int64_t>{3}));
  ASSERT_EQ(short_plan.batches.size(), 1u);
  EXPECT_EQ(short_plan.batches[0].size(), 3u);
}

TEST(StepPlan, ValidationBatchesAreDealtRoundRobin) {
  const auto scenes = scene_ids(7);
  const auto rank0 = plan_validation(scenes, 2, 0, 2);
  const auto rank1 = plan_validation(scenes, 2, 1, 2);
  EXPECT_EQ(rank0.num_steps, 4);
  ASSERT_EQ(rank0.slots.size(), 2u);
  ASSERT_EQ(rank1.slots.size(), 2u);
  EXPECT_EQ(rank0.slots[1].step, 2);
  EXPECT_EQ(rank0.slots[1].slot, -1);
  EXPECT_EQ(rank1.batches[1], (std::vector<int64_t>{112}));  // the last batch: one scene
  EXPECT_EQ(rank0.batches[0], (std::vector<int64_t>{100, 102}));
}

TEST(StepPlan, BatchSeedsDependOnEveryCoordinate) {
  std::set<uint64_t> seeds;
  for (int64_t epoch = 0; epoch < 3; ++epoch) {
    for (int64_t step = 0; step < 3; ++step) {
      for (int64_t slot = -1; slot < 3; ++slot) seeds.insert(batch_torch_seed(5, epoch, step, slot));
    }
  }
  EXPECT_EQ(seeds.size(), 36u);
  EXPECT_EQ(batch_torch_seed(5, 1, 2, 0), batch_torch_seed(5, 1, 2, 0));
  EXPECT_NE(batch_torch_seed(5, 1, 2, 0), batch_torch_seed(6, 1, 2, 0));
  EXPECT_LT(batch_torch_seed(5, 1, 2, 0), uint64_t{1} << 63);  // torch takes it as a signed seed
}

}  // namespace
}  // namespace jp::train
