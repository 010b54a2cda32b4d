// The named sums of an epoch: `+=`, their flat form (what the ranks all-reduce) and the means
// they give the epoch's record.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include <vector>

#include "jp/core/check.h"
#include "jp/train/epoch_sums.h"

namespace jp::train {
namespace {

losses::LossTerms terms_of(float loss, float cls, float reg, float yaw, float kl) {
  losses::LossTerms terms;
  terms.loss = torch::tensor(loss);
  terms.cls_loss = torch::tensor(cls);
  terms.reg_loss = torch::tensor(reg);
  terms.yaw_loss = torch::tensor(yaw);
  terms.kl_loss = torch::tensor(kl);
  return terms;
}

// The sum over ranks of their flat forms (what the all-reduce computes).
template <typename Sums>
Sums reduced(const std::vector<Sums>& ranks) {
  std::vector<double> total(Sums::kFlatSize, 0.0);
  for (const Sums& sums : ranks) {
    const auto flat = sums.to_flat();
    for (size_t i = 0; i < flat.size(); ++i) total[i] += flat[i];
  }
  return Sums::from_flat(total);
}

TEST(LossSums, AddsByNameAndRoundTripsFlat) {
  LossSums a{1.0, 2.0, 3.0, 4.0, 5.0};
  const LossSums b{0.5, 0.25, 0.125, 0.0625, 0.03125};
  a += b;
  EXPECT_EQ(a.loss, 1.5);
  EXPECT_EQ(a.cls, 2.25);
  EXPECT_EQ(a.reg, 3.125);
  EXPECT_EQ(a.yaw, 4.0625);
  EXPECT_EQ(a.kl, 5.03125);
  const auto flat = a.to_flat();
  EXPECT_EQ(flat[0], a.loss);
  EXPECT_EQ(flat[4], a.kl);
  const LossSums back = LossSums::from_flat(flat);
  EXPECT_EQ(back.to_flat(), flat);
  EXPECT_EQ(a.scaled(2.0).reg, 6.25);
  EXPECT_EQ(a.mean_over(2.0).cls, 1.125);
  EXPECT_THROW(LossSums::from_flat(std::vector<double>(4, 0.0)), ContractError);
}

TEST(LossSums, OfLossTermsInFlatOrder) {
  const auto terms = terms_of(1.5f, 0.5f, 0.75f, 0.125f, 0.25f);
  const LossSums sums = LossSums::of(terms);
  EXPECT_EQ(sums.loss, 1.5);
  EXPECT_EQ(sums.cls, 0.5);
  EXPECT_EQ(sums.reg, 0.75);
  EXPECT_EQ(sums.yaw, 0.125);
  EXPECT_EQ(sums.kl, 0.25);
  const auto flat = LossSums::flat_tensor(terms);
  EXPECT_EQ(flat.dtype(), torch::kFloat32);
  ASSERT_EQ(flat.numel(), static_cast<int64_t>(LossSums::kFlatSize));
  for (size_t i = 0; i < LossSums::kFlatSize; ++i) {
    EXPECT_EQ(flat[static_cast<int64_t>(i)].item<double>(), sums.to_flat()[i]) << i;
  }
}

TEST(TrainSums, StepSharesAddUpToTheStep) {
  // One step of 4 scenes on two ranks: batches of 3 and 1 scenes, weighted by their share.
  const auto rank0 = TrainSums::flat_tensor(terms_of(2.0f, 1.0f, 0.5f, 0.25f, 0.0f), 0.75, 3);
  const auto rank1 = TrainSums::flat_tensor(terms_of(4.0f, 2.0f, 1.0f, 0.5f, 0.0f), 0.25, 1);
  const TrainSums a = TrainSums::from_flat_tensor(rank0);
  const TrainSums b = TrainSums::from_flat_tensor(rank1);
  EXPECT_EQ(a.scenes, 3.0);
  EXPECT_EQ(a.loss.loss, 1.5);
  const TrainSums step = TrainSums::from_flat_tensor(rank0 + rank1);  // the all-reduce
  EXPECT_EQ(step.loss.loss, 2.5);
  EXPECT_EQ(step.loss.cls, 1.25);
  EXPECT_EQ(step.scenes, 4.0);
  TrainSums added = a;
  added += b;
  EXPECT_EQ(added.to_flat(), step.to_flat());
  EXPECT_EQ(reduced<TrainSums>({a, b}).to_flat(), step.to_flat());

  TrainSums epoch;
  epoch += step;
  epoch += step;
  eval::RunRecord record;
  epoch.write_means(2, &record);
  EXPECT_EQ(record.train_loss, 2.5);
  EXPECT_EQ(record.train_cls, 1.25);
  EXPECT_EQ(record.train_reg, 0.625);
  EXPECT_EQ(record.train_yaw, 0.3125);
  EXPECT_EQ(record.train_kl, 0.0);
  EXPECT_EQ(record.train_scenes, 8);
}

TEST(ValidationSums, WeightsByScenesAndRoundTripsFlat) {
  SimplEvalMetrics m1;
  m1.minade_1 = 2.0, m1.minfde_1 = 4.0, m1.mr_1 = 1.0, m1.brier_fde_1 = 5.0;
  m1.minade_k = 1.0, m1.minfde_k = 2.0, m1.mr_k = 0.0, m1.brier_fde_k = 3.0;
  m1.num_scenes = 3;
  SimplEvalMetrics m2 = m1;
  m2.minade_1 = 6.0, m2.mr_k = 1.0, m2.num_scenes = 1;
  const ValidationSums a = ValidationSums::of_batch({1.0, 0.5, 0.25, 0.125, 0.0625}, 3, m1);
  const ValidationSums b = ValidationSums::of_batch({3.0, 1.5, 0.75, 0.375, 0.1875}, 1, m2);
  EXPECT_EQ(a.loss.loss, 3.0);
  EXPECT_EQ(a.scenes, 3.0);
  EXPECT_EQ(a.metric_sums.minade_1, 6.0);
  EXPECT_EQ(a.metric_scenes, 3.0);

  ValidationSums total = a;
  total += b;
  const ValidationSums back = ValidationSums::from_flat(total.to_flat());
  EXPECT_EQ(back.to_flat(), total.to_flat());
  EXPECT_EQ(reduced<ValidationSums>({a, b}).to_flat(), total.to_flat());
  EXPECT_THROW(ValidationSums::from_flat(std::vector<double>(3, 0.0)), ContractError);

  eval::RunRecord record;
  total.write_means(&record);
  EXPECT_TRUE(record.validated);
  EXPECT_EQ(record.val_loss, 1.5);   // (1 * 3 + 3 * 1) / 4
  EXPECT_EQ(record.val_cls, 0.75);
  EXPECT_EQ(record.val_kl, 0.09375);
  EXPECT_EQ(record.val.num_scenes, 4);
  EXPECT_EQ(record.val.minade_1, 3.0);  // (2 * 3 + 6 * 1) / 4
  EXPECT_EQ(record.val.mr_k, 0.25);
  EXPECT_EQ(record.val.brier_fde_k, 3.0);
}

TEST(ValidationSums, NoScoredScenesLeavesTheMetricsAtZero) {
  SimplEvalMetrics none;  // a batch whose scenes all lack a future
  const ValidationSums sums = ValidationSums::of_batch({1.0, 0.5, 0.25, 0.125, 0.0}, 2, none);
  eval::RunRecord record;
  sums.write_means(&record);
  EXPECT_TRUE(record.validated);
  EXPECT_EQ(record.val_loss, 1.0);
  EXPECT_EQ(record.val.num_scenes, 0);
  EXPECT_EQ(record.val.minfde_k, 0.0);
}

}  // namespace
}  // namespace jp::train
