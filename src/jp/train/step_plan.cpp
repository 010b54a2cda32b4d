#include "jp/train/step_plan.h"

#include <algorithm>

#include "jp/core/log.h"

namespace jp::train {

namespace {

uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

std::vector<int64_t> epoch_permutation(int64_t n, uint64_t seed, int64_t epoch) {
  std::vector<int64_t> order(static_cast<size_t>(std::max<int64_t>(n, 0)));
  for (int64_t i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
  uint64_t state = seed * 0x2545F4914F6CDD1Dull + static_cast<uint64_t>(epoch) + 1;
  for (int64_t i = n - 1; i > 0; --i) {
    // Unbiased index in [0, i] by rejection.
    const uint64_t bound = static_cast<uint64_t>(i) + 1;
    const uint64_t limit = UINT64_MAX - UINT64_MAX % bound;
    uint64_t r = splitmix64(state);
    while (r >= limit) r = splitmix64(state);
    std::swap(order[static_cast<size_t>(i)], order[static_cast<size_t>(r % bound)]);
  }
  return order;
}

uint64_t batch_torch_seed(uint64_t seed, int64_t epoch, int64_t step, int64_t slot) {
  uint64_t state = seed ^ (0xD1B54A32D192ED03ull * static_cast<uint64_t>(epoch + 1));
  state = splitmix64(state) ^ (0x9E3779B97F4A7C15ull * static_cast<uint64_t>(step + 1));
  state = splitmix64(state) ^ (0xBF58476D1CE4E5B9ull * static_cast<uint64_t>(slot + 2));
  return splitmix64(state) >> 1;
}

std::vector<int64_t> usable_scenes(const data::SceneDataset& dataset, int64_t limit,
                                   const char* what) {
  const int64_t n = limit > 0 ? std::min(dataset.size(), limit) : dataset.size();
  std::vector<int64_t> out;
  for (int64_t i = 0; i < n; ++i) {
    if (dataset.has_future_steps(i)) out.push_back(i);
  }
  if (static_cast<int64_t>(out.size()) < n) {
    log::warn("{} data: {} of {} scenes have no future steps and are left out", what,
              n - static_cast<int64_t>(out.size()), n);
  }
  return out;
}

PassPlan plan_training_epoch(const std::vector<int64_t>& scenes, uint64_t seed, int64_t epoch,
                             const StepLayout& layout) {
  const auto order = epoch_permutation(static_cast<int64_t>(scenes.size()), seed, epoch);
  const int64_t bs = layout.batch_size;
  const int64_t step_size = layout.step_scenes();
  const int64_t n = static_cast<int64_t>(order.size());
  PassPlan plan;
  plan.num_steps = layout.drop_last ? n / step_size : (n + step_size - 1) / step_size;
  if (plan.num_steps == 0) plan.num_steps = 1;  // fewer scenes than a step: one short step
  for (int64_t step = 0; step < plan.num_steps; ++step) {
    const int64_t step_begin = step * step_size;
    const int64_t step_end = std::min(n, step_begin + step_size);
    plan.step_scenes.push_back(step_end - step_begin);
    for (int64_t m = 0; m < layout.accumulate; ++m) {
      const int64_t slot = layout.rank * layout.accumulate + m;
      const int64_t begin = step_begin + slot * bs;
      const int64_t end = std::min(step_end, begin + bs);
      if (begin >= end) continue;
      std::vector<int64_t> indices;
      for (int64_t i = begin; i < end; ++i) {
        indices.push_back(scenes[static_cast<size_t>(order[static_cast<size_t>(i)])]);
      }
      plan.batches.push_back(std::move(indices));
      plan.slots.push_back({step, slot});
    }
  }
  return plan;
}

PassPlan plan_validation(const std::vector<int64_t>& scenes, int64_t batch_size, int rank,
                         int world_size) {
  const int64_t n = static_cast<int64_t>(scenes.size());
  PassPlan plan;
  plan.num_steps = (n + batch_size - 1) / batch_size;
  for (int64_t batch_idx = rank; batch_idx < plan.num_steps; batch_idx += world_size) {
    const int64_t begin = batch_idx * batch_size;
    plan.batches.emplace_back(scenes.begin() + begin,
                              scenes.begin() + std::min(n, begin + batch_size));
    plan.slots.push_back({batch_idx, -1});
  }
  return plan;
}

}  // namespace jp::train
