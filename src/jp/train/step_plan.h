// Which scenes, slots and ranks make a step (trainer.h, "Steps and data parallelism"), and the
// seeds that make everything random a function of (seed, epoch, position): the epoch's batch
// order and torch's generator seed per batch. Pure functions of their arguments, identical on
// every platform and every rank.
#pragma once

#include <cstdint>
#include <vector>

#include "jp/core/status.h"
#include "jp/data/scene_dataset.h"

namespace jp::train {

// The seeded batch order of an epoch: a permutation of [0, n) (Fisher-Yates driven by
// splitmix64(seed, epoch)); identical on every platform and every rank.
std::vector<int64_t> epoch_permutation(int64_t n, uint64_t seed, int64_t epoch);

// torch's generator seed for the dropout masks (and CVAE noise) of one batch: training slot
// `slot` of step `step`, or validation batch `step` with slot -1.
uint64_t batch_torch_seed(uint64_t seed, int64_t epoch, int64_t step, int64_t slot);

// The scenes a pass draws from: the first `limit` (0: all) of `dataset` whose scene has at least
// one future step (test-split scenes have none and teach nothing); logs how many were left out,
// naming the data as `what`. Reads record headers only.
std::vector<int64_t> usable_scenes(const data::SceneDataset& dataset, int64_t limit,
                                   const char* what);

// How a step is cut: ranks x accumulate slots of batch_size scenes.
struct StepLayout {
  int64_t batch_size = 1;
  int64_t accumulate = 1;  // slots per rank and step
  int rank = 0;
  int world_size = 1;
  bool drop_last = false;  // leave out a short last step

  int64_t step_scenes() const { return batch_size * accumulate * world_size; }
};

// Where one of this rank's batches sits.
struct BatchSlot {
  int64_t step = 0;  // the optimizer step of the epoch (validation: the batch's index)
  int64_t slot = 0;  // rank * accumulate + m over all ranks (validation: -1)
};

struct PassPlan {
  int64_t num_steps = 0;             // steps of the epoch (validation: batches over all ranks)
  std::vector<int64_t> step_scenes;  // per step: its scenes over all ranks (training only)
  std::vector<std::vector<int64_t>> batches;  // this rank's batches in loop order (dataset indices)
  std::vector<BatchSlot> slots;               // per batch
};

// An epoch of training over `scenes` (dataset indices) in the order of epoch_permutation: step s
// takes the next step_scenes() of the order, rank r its slots r*accumulate .. (r+1)*accumulate-1.
// A short last step leaves some slots empty (they are not in `batches`); fewer scenes than a step
// make one short step.
PassPlan plan_training_epoch(const std::vector<int64_t>& scenes, uint64_t seed, int64_t epoch,
                             const StepLayout& layout);

// A validation pass: batches of batch_size scenes in order, dealt round-robin to the ranks.
PassPlan plan_validation(const std::vector<int64_t>& scenes, int64_t batch_size, int rank,
                         int world_size);

}  // namespace jp::train
