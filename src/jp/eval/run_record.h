// The record of one training epoch (a line of `<run>/metrics.jsonl`, a row of `metrics.csv`) and
// its one codec: the trainer (train/run_folder.h) writes with it, `plot-run` and the figures
// (render/run_history.h) read with it. Torch-free, so that plotting needs neither torch nor
// train/ (architecture.md §1).
//
// On disk epochs count from 1 (evaluation.md, "One way to count"); in memory from 0. A NaN is
// written as JSON null and read back as NaN (a gap in the curves); in the CSV it prints as nan.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "jp/core/status.h"

namespace jp::eval {

// The two files of a run folder that hold the records (train/run_folder.h names the others).
inline constexpr char kMetricsJsonlName[] = "metrics.jsonl";
inline constexpr char kMetricsCsvName[] = "metrics.csv";

// SIMPL's training-time evaluator on the focal agent (train/simpl_evaluator.h): K = 1 and K
// modes, means over num_scenes scenes.
struct ValidationMetrics {
  double minade_1 = 0, minfde_1 = 0, mr_1 = 0, brier_fde_1 = 0;  // m, m, ratio, m
  double minade_k = 0, minfde_k = 0, mr_k = 0, brier_fde_k = 0;
  int64_t num_scenes = 0;  // scenes averaged (the metrics are means over them)

  // Scene-count-weighted merge of two means (the exact mean over all scenes, like evaluation.py).
  void merge(const ValidationMetrics& other);
};

struct RunRecord {
  int64_t epoch = 0;  // 0-based (1-based in the files)
  double lr = 0;
  double train_loss = 0, train_cls = 0, train_reg = 0, train_yaw = 0;  // means over steps
  double train_kl = 0;  // beta * KL (ELBO runs); absent in files before the ELBO: 0
  int64_t train_scenes = 0;
  double train_seconds = 0;
  bool validated = false;  // the val_* fields and `val` hold numbers only when true
  double val_loss = 0, val_cls = 0, val_reg = 0, val_yaw = 0;  // means over scenes
  double val_kl = 0;
  ValidationMetrics val;
  bool best = false;  // the best validation brier_fde_k so far
};

// One metrics.jsonl line (a JSON object, no newline), byte for byte as the trainer has always
// written it: epoch, lr, train_*, validated, the val_* keys when validated, best.
std::string to_json_line(const RunRecord& record);

// The record of one metrics.jsonl line. Errors give the cause only: "not valid JSON (at byte
// N)", "expected a JSON object", "missing key 'K'", "'K' must be a number" (or an integer, or
// true or false), "'epoch' must be >= 1 (epochs count from 1)".
Expected<RunRecord> parse_run_record(std::string_view line);

// Every record of metrics.jsonl text, in file order; blank lines are skipped. Errors are
// "<name>:<line>: <cause>".
Expected<std::vector<RunRecord>> parse_run_records(std::string_view text, const std::string& name);

// metrics.csv: the header line and one row per record (each with its newline). The columns are
// the JSON keys without "validated"; the val_* cells of an epoch without validation are empty.
const std::string& run_record_csv_header();
std::string to_csv_row(const RunRecord& record);

}  // namespace jp::eval
