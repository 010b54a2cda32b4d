// The per-epoch metrics of a training run (`<run>/metrics.jsonl`, written by jp::train): one
// JSON object per line and epoch. Parsed here so that plotting needs neither torch nor train/.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "jp/core/status.h"

namespace jp::render {

// Validation numbers of one epoch (only when it was validated). A value written as JSON null
// (a NaN in the trainer) is NaN here and leaves a gap in the curves.
struct ValidationRecord {
  double loss = 0.0;
  double cls = 0.0;
  double reg = 0.0;
  double yaw = 0.0;
  int64_t scenes = 0;
  double minade_1 = 0.0;  // m
  double minfde_1 = 0.0;  // m
  double mr_1 = 0.0;
  double brier_fde_1 = 0.0;
  double minade_k = 0.0;  // m
  double minfde_k = 0.0;  // m
  double mr_k = 0.0;
  double brier_fde_k = 0.0;
};

struct EpochRecord {
  int64_t epoch = 1;  // 1-based, as written (docs/evaluation.md: one way to count)
  double lr = 0.0;
  double train_loss = 0.0;
  double train_cls = 0.0;
  double train_reg = 0.0;
  double train_yaw = 0.0;
  int64_t train_scenes = 0;
  double train_seconds = 0.0;
  std::optional<ValidationRecord> val;  // present iff "validated" is true
  bool best = false;
};

struct RunHistory {
  std::string name;                  // the run folder's name
  std::vector<EpochRecord> epochs;   // sorted by epoch; a repeated epoch (resumed run): last wins
};

// Parses metrics.jsonl text; errors are "<name>:<line>: <cause>" (not JSON, not an object,
// missing key, wrong type). Blank lines are skipped; a file without any epoch is an error.
Expected<RunHistory> parse_run_history(std::string_view text, const std::string& name);

// Reads `<run_dir>/metrics.jsonl` (the run is named after the folder).
Expected<RunHistory> read_run_history(const std::filesystem::path& run_dir);

}  // namespace jp::render
