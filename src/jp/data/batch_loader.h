// Background batch loading: collated batches of a SceneDataset produced ahead of the training
// loop by worker threads, handed out strictly in order, with bounded memory.
//
// The training loop asks for batch k, k+1, ... (next()); `workers` threads claim batches in
// order and collate them (record decompression, optional flip, the RPE, the concatenation) while
// the model computes. At most `workers * prefetch` batches are ready or being made at any time,
// so memory stays bounded however fast the workers are. With `collate.pin_memory` the batches
// are collated into page-locked memory, so that the copy to a GPU can be non-blocking
// (SceneBatch::to, SceneTargets::to). The batches, their order and their values do not depend on
// the number of workers (tested): what a run computes is the same with 0, 1 or 8.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "jp/core/status.h"
#include "jp/data/collate.h"
#include "jp/data/scene_dataset.h"

namespace jp::data {

struct LoaderOptions {
  int workers = 0;   // 0: next() collates on the caller's thread (no prefetch)
  int prefetch = 2;  // batches ready or in the making, per worker
  CollateOptions collate;
};

class BatchLoader {
 public:
  // `dataset` must outlive the loader and must not change epoch (set_epoch) while it runs.
  // `batches[k]` are the dataset indices of batch k.
  BatchLoader(const SceneDataset& dataset, std::vector<std::vector<int64_t>> batches,
              LoaderOptions options = {});
  ~BatchLoader();  // stops the workers (a batch being made is finished first) and joins them
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;

  int64_t size() const { return static_cast<int64_t>(batches_.size()); }
  int64_t remaining() const { return size() - next_take_; }
  // Batch `next` in order. A batch whose scenes cannot be read is an error (naming shard and
  // record); the following batches are still delivered.
  Expected<CollatedBatch> next();
  // The most batches held (ready or in the making) at one time so far.
  int64_t peak_in_flight() const;

 private:
  Expected<CollatedBatch> make(int64_t k) const;
  void work();

  const SceneDataset& dataset_;
  std::vector<std::vector<int64_t>> batches_;
  LoaderOptions options_;
  int64_t capacity_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable produced_;
  std::condition_variable consumed_;
  std::vector<std::optional<Expected<CollatedBatch>>> slots_;  // [capacity_], batch k at k % capacity_
  int64_t next_claim_ = 0;
  int64_t next_take_ = 0;
  int64_t peak_ = 0;
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace jp::data
