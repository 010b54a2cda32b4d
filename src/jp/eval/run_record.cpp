#include "jp/eval/run_record.h"

#include <array>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <type_traits>
#include <variant>

namespace jp::eval {

namespace {

// One column of the schema. The table below is the only list of the keys: JSON, CSV header and
// rows all walk it in order.
using Member = std::variant<int64_t RunRecord::*, double RunRecord::*, bool RunRecord::*,
                            int64_t ValidationMetrics::*, double ValidationMetrics::*>;

struct FieldFlags {
  bool validation = false;  // only in a validated epoch (JSON: absent; CSV: an empty cell)
  bool optional = false;    // absent in files before it existed: keeps its default
  bool in_csv = true;
  bool csv_ms = false;  // a double with three decimals (seconds to the ms), else "%.9g"
};

struct Field {
  const char* key;
  Member member;
  FieldFlags flags = {};
};

const std::array<Field, 25> kFields = {{
    {"epoch", &RunRecord::epoch},
    {"lr", &RunRecord::lr},
    {"train_loss", &RunRecord::train_loss},
    {"train_cls", &RunRecord::train_cls},
    {"train_reg", &RunRecord::train_reg},
    {"train_yaw", &RunRecord::train_yaw},
    {"train_kl", &RunRecord::train_kl, {.optional = true}},
    {"train_scenes", &RunRecord::train_scenes},
    {"train_seconds", &RunRecord::train_seconds, {.csv_ms = true}},
    {"validated", &RunRecord::validated, {.in_csv = false}},
    {"val_loss", &RunRecord::val_loss, {.validation = true}},
    {"val_cls", &RunRecord::val_cls, {.validation = true}},
    {"val_reg", &RunRecord::val_reg, {.validation = true}},
    {"val_yaw", &RunRecord::val_yaw, {.validation = true}},
    {"val_kl", &RunRecord::val_kl, {.validation = true, .optional = true}},
    {"val_scenes", &ValidationMetrics::num_scenes, {.validation = true}},
    {"val_minade_1", &ValidationMetrics::minade_1, {.validation = true}},
    {"val_minfde_1", &ValidationMetrics::minfde_1, {.validation = true}},
    {"val_mr_1", &ValidationMetrics::mr_1, {.validation = true}},
    {"val_brier_fde_1", &ValidationMetrics::brier_fde_1, {.validation = true}},
    {"val_minade_k", &ValidationMetrics::minade_k, {.validation = true}},
    {"val_minfde_k", &ValidationMetrics::minfde_k, {.validation = true}},
    {"val_mr_k", &ValidationMetrics::mr_k, {.validation = true}},
    {"val_brier_fde_k", &ValidationMetrics::brier_fde_k, {.validation = true}},
    {"best", &RunRecord::best},
}};

bool is_epoch(const Field& field) {
  return std::holds_alternative<int64_t RunRecord::*>(field.member) &&
         std::get<int64_t RunRecord::*>(field.member) == &RunRecord::epoch;
}

// Calls `f` with a reference to the field's value in `record` (int64_t, double or bool).
template <typename Record, typename F>
void visit_field(Record& record, const Field& field, F&& f) {
  std::visit(
      [&](auto member) {
        if constexpr (requires { record.*member; }) {
          f(record.*member);
        } else {
          f(record.val.*member);
        }
      },
      field.member);
}

using nlohmann::json;

// Reads one key into `value`; returns the cause of a failure (empty on success).
std::string read_value(const json& value, const char* key, int64_t* out) {
  if (!value.is_number_integer()) return std::string("'") + key + "' must be an integer";
  *out = value.get<int64_t>();
  return {};
}

std::string read_value(const json& value, const char* key, double* out) {
  if (value.is_null()) {  // a NaN when written
    *out = std::numeric_limits<double>::quiet_NaN();
    return {};
  }
  if (!value.is_number()) return std::string("'") + key + "' must be a number";
  *out = value.get<double>();
  return {};
}

std::string read_value(const json& value, const char* key, bool* out) {
  if (!value.is_boolean()) return std::string("'") + key + "' must be true or false";
  *out = value.get<bool>();
  return {};
}

}  // namespace

void ValidationMetrics::merge(const ValidationMetrics& other) {
  const int64_t total = num_scenes + other.num_scenes;
  if (total == 0) return;
  const double a = static_cast<double>(num_scenes) / static_cast<double>(total);
  const double b = 1.0 - a;
  for (double ValidationMetrics::*field :
       {&ValidationMetrics::minade_1, &ValidationMetrics::minfde_1, &ValidationMetrics::mr_1,
        &ValidationMetrics::brier_fde_1, &ValidationMetrics::minade_k, &ValidationMetrics::minfde_k,
        &ValidationMetrics::mr_k, &ValidationMetrics::brier_fde_k}) {
    this->*field = a * (this->*field) + b * (other.*field);
  }
  num_scenes = total;
}

std::string to_json_line(const RunRecord& record) {
  nlohmann::ordered_json j;
  for (const Field& field : kFields) {
    if (field.flags.validation && !record.validated) continue;
    visit_field(record, field, [&](const auto& value) {
      if constexpr (std::is_same_v<std::decay_t<decltype(value)>, int64_t>) {
        j[field.key] = is_epoch(field) ? value + 1 : value;
      } else {
        j[field.key] = value;
      }
    });
  }
  return j.dump();
}

Expected<RunRecord> parse_run_record(std::string_view line) {
  json j;
  try {
    j = json::parse(line);
  } catch (const json::parse_error& e) {
    return Error("not valid JSON (at byte " + std::to_string(e.byte) + ")");
  }
  if (!j.is_object()) return Error("expected a JSON object");
  RunRecord record;
  for (const Field& field : kFields) {
    if (field.flags.validation && !record.validated) continue;
    const auto it = j.find(field.key);
    if (it == j.end()) {
      if (field.flags.optional) continue;
      return Error(std::string("missing key '") + field.key + "'");
    }
    std::string cause;
    visit_field(record, field, [&](auto& value) { cause = read_value(*it, field.key, &value); });
    if (!cause.empty()) return Error(cause);
    if (is_epoch(field)) {
      if (record.epoch < 1) return Error("'epoch' must be >= 1 (epochs count from 1)");
      record.epoch -= 1;
    }
  }
  return record;
}

Expected<std::vector<RunRecord>> parse_run_records(std::string_view text, const std::string& name) {
  std::vector<RunRecord> records;
  size_t line_no = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    auto record = parse_run_record(line);
    if (!record) return Error(name + ":" + std::to_string(line_no) + ": " + record.error());
    records.push_back(*record);
  }
  return records;
}

const std::string& run_record_csv_header() {
  static const std::string header = [] {
    std::string out;
    for (const Field& field : kFields) {
      if (!field.flags.in_csv) continue;
      if (!out.empty()) out += ',';
      out += field.key;
    }
    return out + "\n";
  }();
  return header;
}

std::string to_csv_row(const RunRecord& record) {
  std::string row;
  bool first = true;
  for (const Field& field : kFields) {
    if (!field.flags.in_csv) continue;
    if (!first) row += ',';
    first = false;
    if (field.flags.validation && !record.validated) continue;  // an empty cell
    char cell[64];
    visit_field(record, field, [&](const auto& value) {
      using T = std::decay_t<decltype(value)>;
      if constexpr (std::is_same_v<T, int64_t>) {
        std::snprintf(cell, sizeof(cell), "%ld",
                      static_cast<long>(is_epoch(field) ? value + 1 : value));
      } else if constexpr (std::is_same_v<T, double>) {
        std::snprintf(cell, sizeof(cell), field.flags.csv_ms ? "%.3f" : "%.9g", value);
      } else {
        std::snprintf(cell, sizeof(cell), "%d", value ? 1 : 0);
      }
    });
    row += cell;
  }
  return row + "\n";
}

}  // namespace jp::eval
