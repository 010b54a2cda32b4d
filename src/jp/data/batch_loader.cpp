#include "jp/data/batch_loader.h"

#include <algorithm>
#include <exception>
#include <string>

namespace jp::data {

BatchLoader::BatchLoader(const SceneDataset& dataset, std::vector<std::vector<int64_t>> batches,
                         LoaderOptions options)
    : dataset_(dataset), batches_(std::move(batches)), options_(options) {
  JP_CHECK(options_.workers >= 0 && options_.prefetch >= 1,
           "BatchLoader: workers must be >= 0 and prefetch >= 1");
  if (options_.workers == 0 || batches_.empty()) return;
  capacity_ = static_cast<int64_t>(options_.workers) * options_.prefetch;
  slots_.resize(static_cast<size_t>(capacity_));
  const int threads = static_cast<int>(std::min<int64_t>(options_.workers, size()));
  threads_.reserve(static_cast<size_t>(threads));
  for (int t = 0; t < threads; ++t) threads_.emplace_back([this] { work(); });
}

BatchLoader::~BatchLoader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  consumed_.notify_all();
  for (std::thread& thread : threads_) thread.join();
}

Expected<CollatedBatch> BatchLoader::make(int64_t k) const {
  // A failed internal check in one batch must not take the process down from a worker thread.
  try {
    return dataset_.collate_with_targets(batches_[static_cast<size_t>(k)], options_.collate);
  } catch (const std::exception& e) {
    return Error{std::string("batch ") + std::to_string(k) + ": " + e.what()};
  }
}

void BatchLoader::work() {
  for (;;) {
    int64_t k = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      consumed_.wait(lock, [this] {
        return stop_ || next_claim_ >= size() || next_claim_ < next_take_ + capacity_;
      });
      if (stop_ || next_claim_ >= size()) return;
      k = next_claim_++;
      peak_ = std::max(peak_, next_claim_ - next_take_);
    }
    auto batch = make(k);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      slots_[static_cast<size_t>(k % capacity_)].emplace(std::move(batch));
    }
    produced_.notify_all();
  }
}

Expected<CollatedBatch> BatchLoader::next() {
  JP_CHECK(next_take_ < size(), "BatchLoader::next: all ", size(), " batches were taken");
  if (threads_.empty()) {
    peak_ = 1;
    return make(next_take_++);
  }
  std::unique_lock<std::mutex> lock(mutex_);
  auto& slot = slots_[static_cast<size_t>(next_take_ % capacity_)];
  produced_.wait(lock, [&] { return slot.has_value(); });
  Expected<CollatedBatch> batch = std::move(*slot);
  slot.reset();
  ++next_take_;
  lock.unlock();
  consumed_.notify_all();
  return batch;
}

int64_t BatchLoader::peak_in_flight() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return peak_;
}

}  // namespace jp::data
