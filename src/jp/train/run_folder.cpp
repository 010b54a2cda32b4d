#include "jp/train/run_folder.h"

#include "jp/core/file_util.h"

namespace jp::train {

Status RunFolder::open_for_writing(bool resume) {
  std::error_code ec;
  if (!resume && std::filesystem::exists(last_checkpoint(), ec)) {
    return Error(dir_.string() + ": holds a run already (" + kLastCheckpointName +
                 "); use --resume to continue it or another --out");
  }
  JP_ASSIGN_OR_RETURN(lock_, DirLock::acquire(dir_, "run folder"));
  return {};
}

Status RunFolder::write_config(const std::string& config_text) const {
  return write_file_atomic(dir_ / kConfigName, config_text);
}

Status RunFolder::write_metrics(const std::vector<eval::RunRecord>& records) const {
  std::string jsonl;
  std::string csv = eval::run_record_csv_header();
  for (const auto& record : records) {
    jsonl += eval::to_json_line(record) + "\n";
    csv += eval::to_csv_row(record);
  }
  JP_RETURN_IF_ERROR(write_file_atomic(dir_ / kMetricsJsonlName, jsonl));
  return write_file_atomic(dir_ / kMetricsCsvName, csv);
}

Expected<std::vector<eval::RunRecord>> RunFolder::read_metrics() const {
  const auto path = dir_ / kMetricsJsonlName;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::vector<eval::RunRecord>{};
  JP_ASSIGN_OR_RETURN(const std::string text, read_file_text(path, 64 << 20));
  return eval::parse_run_records(text, path.string());
}

Status RunFolder::check_resume_identity(const TrainConfig& requested,
                                        const std::string& checkpoint_text) const {
  const auto last = last_checkpoint();
  auto stored = load_train_config_text(checkpoint_text, last.string(), {});
  if (!stored) return Error("--resume: " + stored.error());
  const auto folder_config = dir_ / kConfigName;
  std::error_code ec;
  if (std::filesystem::exists(folder_config, ec)) {
    auto folder = load_train_config(folder_config.string(), {});
    if (!folder) return Error("--resume: " + folder.error());
    if (const std::string diff = first_identity_difference(*stored, *folder); !diff.empty()) {
      return Error("--resume: " + last.string() + " is not the checkpoint of the run in " +
                   dir_.string() + " (" + diff + " in the checkpoint vs " + kConfigName +
                   "); refusing to mix two models in one run folder");
    }
  }
  if (const std::string diff = first_identity_difference(*stored, requested); !diff.empty()) {
    std::string may;
    for (const auto& key : resumable_keys()) may += (may.empty() ? "" : ", ") + key;
    return Error("--resume: the run's configuration cannot change on resume (" + diff +
                 " in the checkpoint vs requested); only " + may + " may");
  }
  return {};
}

Expected<std::vector<eval::RunRecord>> RunFolder::history_before(int64_t epochs_done) const {
  auto records = read_metrics();
  if (!records) return Error("resume: " + records.error());
  std::vector<eval::RunRecord> history;
  for (auto& record : *records) {
    if (record.epoch >= epochs_done) break;
    history.push_back(record);
  }
  if (static_cast<int64_t>(history.size()) != epochs_done) {
    return Error(dir_.string() + ": " + kMetricsJsonlName + " has " +
                 std::to_string(history.size()) + " epochs but the checkpoint " +
                 std::to_string(epochs_done));
  }
  return history;
}

std::string RunFolder::last_good_checkpoint_text(int64_t epochs_done) const {
  if (epochs_done == 0) {
    return "no checkpoint was written yet (the run stopped in its first epoch)";
  }
  return "the last good checkpoint is " + last_checkpoint().string() + " (after epoch " +
         std::to_string(epochs_done) + ")";
}

}  // namespace jp::train
