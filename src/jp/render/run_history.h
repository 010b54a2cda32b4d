// The per-epoch metrics of a training run (`<run>/metrics.jsonl`, written by jp::train): one
// JSON object per line and epoch, read with the one codec of eval/run_record.h, so that plotting
// needs neither torch nor train/.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "jp/core/status.h"
#include "jp/eval/run_record.h"

namespace jp::render {

// One epoch as written by the trainer (eval::RunRecord: epochs 0-based in memory, the KL terms of
// ELBO runs included). A value written as JSON null (a NaN in the trainer) is NaN here and leaves
// a gap in the curves.
using EpochRecord = eval::RunRecord;

struct RunHistory {
  std::string name;                 // the run folder's name
  std::vector<EpochRecord> epochs;  // sorted by epoch; a repeated epoch (resumed run): last wins
};

// Parses metrics.jsonl text; errors are "<name>:<line>: <cause>" (not JSON, not an object,
// missing key, wrong type). Blank lines are skipped; a file without any epoch is an error.
Expected<RunHistory> parse_run_history(std::string_view text, const std::string& name);

// Reads `<run_dir>/metrics.jsonl` (the run is named after the folder).
Expected<RunHistory> read_run_history(const std::filesystem::path& run_dir);

}  // namespace jp::render
