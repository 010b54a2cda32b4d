#include "jp/render/run_history.h"

#include <map>

#include "jp/core/file_util.h"

namespace jp::render {

Expected<RunHistory> parse_run_history(std::string_view text, const std::string& name) {
  JP_ASSIGN_OR_RETURN(std::vector<EpochRecord> records, eval::parse_run_records(text, name));
  std::map<int64_t, EpochRecord> by_epoch;
  for (const EpochRecord& record : records) by_epoch[record.epoch] = record;
  if (by_epoch.empty()) return Error{name + ": no epoch records"};
  RunHistory history;
  history.name = name;
  for (auto& [epoch, record] : by_epoch) history.epochs.push_back(record);
  return history;
}

Expected<RunHistory> read_run_history(const std::filesystem::path& run_dir) {
  const std::filesystem::path path = run_dir / eval::kMetricsJsonlName;
  std::error_code ec;
  if (!std::filesystem::is_directory(run_dir, ec)) {
    return Error{run_dir.string() + ": not a run folder"};
  }
  if (!std::filesystem::exists(path, ec)) {
    return Error{path.string() + ": no such file (not a training run folder?)"};
  }
  JP_ASSIGN_OR_RETURN(const std::string text, read_file_text(path, uint64_t{256} << 20));
  JP_ASSIGN_OR_RETURN(RunHistory history, parse_run_history(text, path.string()));
  std::filesystem::path folder = run_dir;
  if (folder.filename().empty()) folder = folder.parent_path();
  history.name = folder.filename().string();
  if (history.name.empty() || history.name == ".") {
    history.name = std::filesystem::absolute(folder).lexically_normal().filename().string();
  }
  return history;
}

}  // namespace jp::render
