// The training loop (simpl-spec.md §5, paper Section V) for every paper model (the
// configuration picks the architecture and the loss): Adam, an epoch-stepped LR schedule,
// shuffled batches from the scene cache with the reference flip augmentation, validation with
// SIMPL's evaluator, metrics per epoch (metrics.csv, metrics.jsonl), atomic checkpoints every
// epoch (last.ckpt) and on the best validation brier-minFDE (best.ckpt), and exact resume.
//
// Determinism: everything random is a function of (seed, epoch, position): the batch order, the
// flip coins (data::flip_decision) and the dropout masks (torch's generator is re-seeded for
// every batch from (seed, epoch, step, slot)). A run resumed from last.ckpt therefore continues
// exactly as the uninterrupted run would have (on the CPU, for a fixed thread count).
//
// Steps and data parallelism: an optimizer step takes the next batch_size x accumulate x ranks
// scenes of the epoch's order and cuts them into slots of batch_size scenes; rank r computes the
// slots r*accumulate .. (r+1)*accumulate-1, each slot's loss weighted by its share of the step's
// scenes, and the gradients are summed over the ranks (Communicator, bucketed all-reduce). The
// step is therefore the same, to float rounding, whether one process accumulates all slots or
// several ranks share them (tests/cli/distributed_test.cpp). Validation batches are dealt out
// round-robin and their sums reduced, so every rank sees the metrics of the whole split. Only
// rank 0 writes the run folder (config, metrics, checkpoints).
//
// The parts: step_plan.h (which scenes, slots and ranks make a step; the seeds), epoch_sums.h
// (the loss and validation sums, reduced as one flat tensor), run_folder.h (config.yaml, the
// metrics files of eval/run_record.h, checkpoint paths, resume checks); trainer_setup.cpp builds
// a Trainer, trainer.cpp runs the loop.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "jp/core/status.h"
#include "jp/eval/run_record.h"
#include "jp/models/motion_model.h"
#include "jp/train/communicator.h"
#include "jp/train/run_folder.h"
#include "jp/train/step_plan.h"
#include "jp/train/train_config.h"

namespace jp::train {

// One epoch of the run, as metrics.jsonl holds it (eval/run_record.h; epochs 0-based here).
using EpochRecord = eval::RunRecord;

struct TrainSummary {
  int64_t first_epoch = 0;      // where this call started (after a resume: > 0)
  int64_t epochs_done = 0;      // epochs completed in total
  std::vector<EpochRecord> history;  // every completed epoch, including those before a resume
  std::optional<int64_t> best_epoch;
};

class Trainer {
 public:
  struct Data {
    std::filesystem::path train_cache;  // SceneDataset folder
    std::filesystem::path val_cache;    // empty: no validation
  };

  // A new run in `run_dir` (which must not hold one), or with `resume` the continuation of the
  // run there (its last.ckpt; `config` then comes from the checkpoint plus overrides, see the CLI).
  // With `comm`, this process is one rank of a data-parallel run: every rank calls create with
  // the same configuration and data (checked), and a failure on one rank stops all of them.
  static Expected<std::unique_ptr<Trainer>> create(TrainConfig config, Data data,
                                                   std::filesystem::path run_dir, bool resume,
                                                   std::shared_ptr<Communicator> comm = nullptr);
  ~Trainer();

  // Trains epochs until `stop_epoch` (exclusive; -1: config.run.epochs). Errors: a non-finite
  // loss (naming the step's scenarios; the last good checkpoint stays), a SIGINT / SIGTERM
  // caught by core/interrupt.h (checked before every step), data or checkpoint I/O failures.
  Expected<TrainSummary> run(int64_t stop_epoch = -1);

  models::MotionModelImpl& model();
  const TrainConfig& config() const { return config_; }
  // "the last good checkpoint is RUN/last.ckpt (after epoch N)", or that none was written yet.
  std::string last_good_checkpoint_text() const;

 private:
  Trainer() = default;
  static Expected<std::unique_ptr<Trainer>> create_local(TrainConfig config, Data data,
                                                         std::filesystem::path run_dir,
                                                         bool resume,
                                                         std::shared_ptr<Communicator> comm);
  bool is_rank0() const;
  Status reduce_gradients(torch::Tensor* step_sums);
  Expected<EpochRecord> train_epoch(int64_t epoch);
  Status validate(EpochRecord* record);
  Status save(const std::filesystem::path& path, int64_t epochs_done);

  struct State;  // trainer_state.h
  std::unique_ptr<State> state_;
  TrainConfig config_;
  RunFolder folder_;
  TrainSummary summary_;
};

// Whether `config.init` can start a model of `config` (reads the file, builds the model, applies
// the weights); the error names the file and the first mismatch. Cheap next to training.
Status check_warm_start(const TrainConfig& config);

// Reads metrics.jsonl of a run folder (RunFolder::read_metrics; plot-run reads it through
// render/run_history.h, with the same codec).
Expected<std::vector<EpochRecord>> read_metrics(const std::filesystem::path& run_dir);

}  // namespace jp::train
