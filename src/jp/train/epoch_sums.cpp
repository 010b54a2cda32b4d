#include "jp/train/epoch_sums.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "jp/core/check.h"

namespace jp::train {

namespace {

// The members of each sum in flat order (the one place that fixes it).
constexpr std::array<double LossSums::*, LossSums::kFlatSize> kLossFields = {
    &LossSums::loss, &LossSums::cls, &LossSums::reg, &LossSums::yaw, &LossSums::kl};
constexpr std::array<double eval::ValidationMetrics::*, 8> kMetricFields = {
    &eval::ValidationMetrics::minade_1, &eval::ValidationMetrics::minfde_1,
    &eval::ValidationMetrics::mr_1,     &eval::ValidationMetrics::brier_fde_1,
    &eval::ValidationMetrics::minade_k, &eval::ValidationMetrics::minfde_k,
    &eval::ValidationMetrics::mr_k,     &eval::ValidationMetrics::brier_fde_k};

void check_size(std::span<const double> flat, size_t expected, const char* what) {
  JP_CHECK(flat.size() == expected, what, ": ", flat.size(), " values, expected ", expected);
}

}  // namespace

LossSums& LossSums::operator+=(const LossSums& other) {
  for (const auto field : kLossFields) this->*field += other.*field;
  return *this;
}

LossSums LossSums::scaled(double factor) const {
  LossSums out = *this;
  for (const auto field : kLossFields) out.*field *= factor;
  return out;
}

LossSums LossSums::mean_over(double count) const {
  LossSums out = *this;
  for (const auto field : kLossFields) out.*field /= count;
  return out;
}

std::array<double, LossSums::kFlatSize> LossSums::to_flat() const {
  std::array<double, kFlatSize> flat{};
  for (size_t i = 0; i < kFlatSize; ++i) flat[i] = this->*kLossFields[i];
  return flat;
}

LossSums LossSums::from_flat(std::span<const double> flat) {
  check_size(flat, kFlatSize, "LossSums::from_flat");
  LossSums out;
  for (size_t i = 0; i < kFlatSize; ++i) out.*kLossFields[i] = flat[i];
  return out;
}

LossSums LossSums::of(const losses::LossTerms& terms) {
  return {terms.loss.item<double>(), terms.cls_loss.item<double>(), terms.reg_loss.item<double>(),
          terms.yaw_loss.item<double>(), terms.kl_loss.item<double>()};
}

torch::Tensor LossSums::flat_tensor(const losses::LossTerms& terms) {
  return torch::stack({terms.loss.detach(), terms.cls_loss.detach(), terms.reg_loss.detach(),
                       terms.yaw_loss.detach(), terms.kl_loss.detach()})
      .to(torch::kCPU, torch::kFloat32);
}

TrainSums& TrainSums::operator+=(const TrainSums& other) {
  loss += other.loss;
  scenes += other.scenes;
  return *this;
}

std::array<double, TrainSums::kFlatSize> TrainSums::to_flat() const {
  std::array<double, kFlatSize> flat{};
  const auto terms = loss.to_flat();
  std::copy(terms.begin(), terms.end(), flat.begin());
  flat[LossSums::kFlatSize] = scenes;
  return flat;
}

TrainSums TrainSums::from_flat(std::span<const double> flat) {
  check_size(flat, kFlatSize, "TrainSums::from_flat");
  TrainSums out;
  out.loss = LossSums::from_flat(flat.first(LossSums::kFlatSize));
  out.scenes = flat[LossSums::kFlatSize];
  return out;
}

TrainSums TrainSums::from_flat_tensor(const torch::Tensor& flat) {
  const auto host = flat.to(torch::kCPU, torch::kFloat64).contiguous();
  JP_CHECK(host.dim() == 1, "TrainSums::from_flat_tensor: a flat tensor, got ", host.sizes());
  return from_flat(
      std::span<const double>(host.data_ptr<double>(), static_cast<size_t>(host.numel())));
}

torch::Tensor TrainSums::flat_tensor(const losses::LossTerms& terms, double weight,
                                     int64_t scenes) {
  // Scene counts stay exact in float32 (below 2^24 per step).
  return torch::cat({LossSums::flat_tensor(terms) * weight,
                     torch::full({1}, static_cast<float>(scenes), torch::kFloat32)});
}

void TrainSums::write_means(int64_t num_steps, eval::RunRecord* record) const {
  const LossSums mean = loss.mean_over(static_cast<double>(num_steps));
  record->train_loss = mean.loss;
  record->train_cls = mean.cls;
  record->train_reg = mean.reg;
  record->train_yaw = mean.yaw;
  record->train_kl = mean.kl;
  record->train_scenes = std::llround(scenes);
}

ValidationSums& ValidationSums::operator+=(const ValidationSums& other) {
  loss += other.loss;
  scenes += other.scenes;
  for (const auto field : kMetricFields) metric_sums.*field += other.metric_sums.*field;
  metric_scenes += other.metric_scenes;
  return *this;
}

std::array<double, ValidationSums::kFlatSize> ValidationSums::to_flat() const {
  std::array<double, kFlatSize> flat{};
  size_t at = 0;
  for (const double term : loss.to_flat()) flat[at++] = term;
  flat[at++] = scenes;
  for (const auto field : kMetricFields) flat[at++] = metric_sums.*field;
  flat[at++] = metric_scenes;
  return flat;
}

ValidationSums ValidationSums::from_flat(std::span<const double> flat) {
  check_size(flat, kFlatSize, "ValidationSums::from_flat");
  ValidationSums out;
  size_t at = 0;
  out.loss = LossSums::from_flat(flat.first(LossSums::kFlatSize));
  at += LossSums::kFlatSize;
  out.scenes = flat[at++];
  for (const auto field : kMetricFields) out.metric_sums.*field = flat[at++];
  out.metric_scenes = flat[at++];
  return out;
}

ValidationSums ValidationSums::of_batch(const LossSums& mean_terms, int64_t scenes,
                                        const SimplEvalMetrics& metrics) {
  ValidationSums out;
  const double w = static_cast<double>(scenes);
  out.loss = mean_terms.scaled(w);
  out.scenes = w;
  const double mw = static_cast<double>(metrics.num_scenes);
  for (const auto field : kMetricFields) out.metric_sums.*field = metrics.*field * mw;
  out.metric_scenes = mw;
  return out;
}

void ValidationSums::write_means(eval::RunRecord* record) const {
  const LossSums mean = loss.mean_over(scenes);
  record->validated = true;
  record->val_loss = mean.loss;
  record->val_cls = mean.cls;
  record->val_reg = mean.reg;
  record->val_yaw = mean.yaw;
  record->val_kl = mean.kl;
  eval::ValidationMetrics metrics;
  metrics.num_scenes = std::llround(metric_scenes);
  if (metrics.num_scenes > 0) {
    for (const auto field : kMetricFields) metrics.*field = metric_sums.*field / metric_scenes;
  }
  record->val = metrics;
}

}  // namespace jp::train
