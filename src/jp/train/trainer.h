// The training loop (simpl-reference.md §5, paper Section V) for every paper model (the
// configuration picks the architecture and the loss): Adam, an epoch-stepped LR schedule,
// shuffled batches from the scene cache with the reference flip augmentation, validation with
// SIMPL's evaluator, metrics per epoch (metrics.csv, metrics.jsonl), atomic checkpoints every
// epoch (last.ckpt) and on the best validation brier-minFDE (best.ckpt), and exact resume.
//
// Determinism: everything random is a function of (seed, epoch): the batch order, the flip coins
// (data::flip_decision) and the dropout masks (torch's generator is re-seeded per epoch). A run
// resumed from last.ckpt therefore continues exactly as the uninterrupted run would have (on the
// CPU, for a fixed thread count).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "jp/core/status.h"
#include "jp/data/scene_dataset.h"
#include "jp/models/motion_model.h"
#include "jp/train/simpl_evaluator.h"
#include "jp/train/train_config.h"

namespace jp::train {

inline constexpr char kLastCheckpointName[] = "last.ckpt";
inline constexpr char kBestCheckpointName[] = "best.ckpt";
inline constexpr char kMetricsJsonlName[] = "metrics.jsonl";
inline constexpr char kMetricsCsvName[] = "metrics.csv";
inline constexpr char kConfigName[] = "config.yaml";

struct EpochRecord {
  int64_t epoch = 0;  // 0-based
  double lr = 0;
  double train_loss = 0, train_cls = 0, train_reg = 0, train_yaw = 0;  // means over batches
  double train_kl = 0;  // beta * KL (ELBO runs)
  int64_t train_scenes = 0;
  double train_seconds = 0;
  bool validated = false;
  double val_loss = 0, val_cls = 0, val_reg = 0, val_yaw = 0;  // means over scenes
  double val_kl = 0;
  SimplEvalMetrics val;
  bool best = false;  // best validation brier_fde_k so far
};

struct TrainSummary {
  int64_t first_epoch = 0;      // where this call started (after a resume: > 0)
  int64_t epochs_done = 0;      // epochs completed in total
  std::vector<EpochRecord> history;  // every completed epoch, including those before a resume
  std::optional<int64_t> best_epoch;
};

// The seeded batch order of an epoch: a permutation of [0, n) (Fisher-Yates driven by
// splitmix64(seed, epoch)); identical on every platform and every rank.
std::vector<int64_t> epoch_permutation(int64_t n, uint64_t seed, int64_t epoch);

class Trainer {
 public:
  struct Data {
    std::filesystem::path train_cache;  // SceneDataset folder
    std::filesystem::path val_cache;    // empty: no validation
  };

  // A new run in `run_dir` (which must not hold one), or with `resume` the continuation of the
  // run there (its last.ckpt; `config` then comes from the checkpoint plus overrides, see the CLI).
  static Expected<std::unique_ptr<Trainer>> create(TrainConfig config, Data data,
                                                   std::filesystem::path run_dir, bool resume);
  ~Trainer();

  // Trains epochs until `stop_epoch` (exclusive; -1: config.run.epochs). Errors: a non-finite
  // loss (the last good checkpoint stays), data or checkpoint I/O failures.
  Expected<TrainSummary> run(int64_t stop_epoch = -1);

  models::MotionModelImpl& model();
  const TrainConfig& config() const { return config_; }

 private:
  Trainer() = default;
  Expected<EpochRecord> train_epoch(int64_t epoch);
  Status validate(EpochRecord* record);
  Status save(const std::filesystem::path& path, int64_t epochs_done);
  Status write_metrics() const;

  struct State;
  std::unique_ptr<State> state_;
  TrainConfig config_;
  std::filesystem::path run_dir_;
  TrainSummary summary_;
};

// Reads metrics.jsonl of a run folder (plot-run, resume).
Expected<std::vector<EpochRecord>> read_metrics(const std::filesystem::path& run_dir);

}  // namespace jp::train
