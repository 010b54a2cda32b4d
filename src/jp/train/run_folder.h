// The run folder of a training run: config.yaml (the full configuration), metrics.jsonl and
// metrics.csv (one eval::RunRecord per epoch, eval/run_record.h), last.ckpt (every epoch) and
// best.ckpt (the best validation brier-minFDE). Files are replaced atomically; one process
// writes (rank 0 of a data-parallel run, holding the folder's DirLock), every rank may read.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "jp/core/dir_lock.h"
#include "jp/core/status.h"
#include "jp/eval/run_record.h"
#include "jp/train/train_config.h"

namespace jp::train {

inline constexpr char kLastCheckpointName[] = "last.ckpt";
inline constexpr char kBestCheckpointName[] = "best.ckpt";
inline constexpr const char* kMetricsJsonlName = eval::kMetricsJsonlName;
inline constexpr const char* kMetricsCsvName = eval::kMetricsCsvName;
inline constexpr char kConfigName[] = "config.yaml";

class RunFolder {
 public:
  RunFolder() = default;
  explicit RunFolder(std::filesystem::path dir) : dir_(std::move(dir)) {}

  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path last_checkpoint() const { return dir_ / kLastCheckpointName; }
  std::filesystem::path best_checkpoint() const { return dir_ / kBestCheckpointName; }

  // Makes this process the folder's writer: refuses a folder that holds a run already unless
  // `resume`, then takes its lock (shared with a caller of this process that holds it already).
  Status open_for_writing(bool resume);

  Status write_config(const std::string& config_text) const;
  // metrics.jsonl and metrics.csv of `records`, each replaced atomically.
  Status write_metrics(const std::vector<eval::RunRecord>& records) const;
  // The records of metrics.jsonl in file order (none when the file is absent); errors are
  // "<file>:<line>: <cause>".
  Expected<std::vector<eval::RunRecord>> read_metrics() const;

  // A resume continues the run of the folder: the checkpoint's configuration must equal the
  // folder's config.yaml and the requested one in every key that defines the run
  // (resumable_key() lists those a resume may change).
  Status check_resume_identity(const TrainConfig& requested,
                               const std::string& checkpoint_text) const;
  // The records of the epochs before `epochs_done` (the checkpoint's): a crash between writing
  // the metrics and the checkpoint leaves one extra row, which this drops. An error when fewer
  // rows than epochs remain.
  Expected<std::vector<eval::RunRecord>> history_before(int64_t epochs_done) const;

  // "the last good checkpoint is DIR/last.ckpt (after epoch N)", or that none was written yet.
  std::string last_good_checkpoint_text(int64_t epochs_done) const;

 private:
  std::filesystem::path dir_;
  DirLock lock_;
};

}  // namespace jp::train
