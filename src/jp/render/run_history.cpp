#include "jp/render/run_history.h"

#include <algorithm>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "jp/core/file_util.h"

namespace jp::render {

namespace {

using nlohmann::json;

// Each getter returns an error message (empty on success).
std::string get_number(const json& object, const char* key, double* out) {
  const auto it = object.find(key);
  if (it == object.end()) return std::string("missing key '") + key + "'";
  if (it->is_null()) {
    *out = std::numeric_limits<double>::quiet_NaN();
    return {};
  }
  if (!it->is_number()) return std::string("'") + key + "' must be a number";
  *out = it->get<double>();
  return {};
}

std::string get_integer(const json& object, const char* key, int64_t* out) {
  const auto it = object.find(key);
  if (it == object.end()) return std::string("missing key '") + key + "'";
  if (!it->is_number_integer()) return std::string("'") + key + "' must be an integer";
  *out = it->get<int64_t>();
  return {};
}

std::string get_bool(const json& object, const char* key, bool* out) {
  const auto it = object.find(key);
  if (it == object.end()) return std::string("missing key '") + key + "'";
  if (!it->is_boolean()) return std::string("'") + key + "' must be true or false";
  *out = it->get<bool>();
  return {};
}

std::string parse_record(const json& j, EpochRecord* r) {
  if (!j.is_object()) return "expected a JSON object";
  std::string e;
  if (!(e = get_integer(j, "epoch", &r->epoch)).empty()) return e;
  if (r->epoch < 1) return "'epoch' must be >= 1 (epochs count from 1)";
  if (!(e = get_number(j, "lr", &r->lr)).empty()) return e;
  if (!(e = get_number(j, "train_loss", &r->train_loss)).empty()) return e;
  if (!(e = get_number(j, "train_cls", &r->train_cls)).empty()) return e;
  if (!(e = get_number(j, "train_reg", &r->train_reg)).empty()) return e;
  if (!(e = get_number(j, "train_yaw", &r->train_yaw)).empty()) return e;
  if (!(e = get_integer(j, "train_scenes", &r->train_scenes)).empty()) return e;
  if (!(e = get_number(j, "train_seconds", &r->train_seconds)).empty()) return e;
  bool validated = false;
  if (!(e = get_bool(j, "validated", &validated)).empty()) return e;
  if (validated) {
    ValidationRecord v;
    if (!(e = get_number(j, "val_loss", &v.loss)).empty()) return e;
    if (!(e = get_number(j, "val_cls", &v.cls)).empty()) return e;
    if (!(e = get_number(j, "val_reg", &v.reg)).empty()) return e;
    if (!(e = get_number(j, "val_yaw", &v.yaw)).empty()) return e;
    if (!(e = get_integer(j, "val_scenes", &v.scenes)).empty()) return e;
    if (!(e = get_number(j, "val_minade_1", &v.minade_1)).empty()) return e;
    if (!(e = get_number(j, "val_minfde_1", &v.minfde_1)).empty()) return e;
    if (!(e = get_number(j, "val_mr_1", &v.mr_1)).empty()) return e;
    if (!(e = get_number(j, "val_brier_fde_1", &v.brier_fde_1)).empty()) return e;
    if (!(e = get_number(j, "val_minade_k", &v.minade_k)).empty()) return e;
    if (!(e = get_number(j, "val_minfde_k", &v.minfde_k)).empty()) return e;
    if (!(e = get_number(j, "val_mr_k", &v.mr_k)).empty()) return e;
    if (!(e = get_number(j, "val_brier_fde_k", &v.brier_fde_k)).empty()) return e;
    r->val = v;
  }
  if (!(e = get_bool(j, "best", &r->best)).empty()) return e;
  return {};
}

}  // namespace

Expected<RunHistory> parse_run_history(std::string_view text, const std::string& name) {
  std::map<int64_t, EpochRecord> by_epoch;
  size_t line_no = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    const std::string where = name + ":" + std::to_string(line_no) + ": ";
    json j;
    try {
      j = json::parse(line);
    } catch (const json::parse_error& e) {
      return Error{where + "not valid JSON (at byte " + std::to_string(e.byte) + ")"};
    }
    EpochRecord record;
    const std::string error = parse_record(j, &record);
    if (!error.empty()) return Error{where + error};
    by_epoch[record.epoch] = record;
  }
  if (by_epoch.empty()) return Error{name + ": no epoch records"};
  RunHistory history;
  history.name = name;
  for (auto& [epoch, record] : by_epoch) history.epochs.push_back(record);
  return history;
}

Expected<RunHistory> read_run_history(const std::filesystem::path& run_dir) {
  const std::filesystem::path path = run_dir / "metrics.jsonl";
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
