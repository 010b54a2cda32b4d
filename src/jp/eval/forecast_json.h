// The forecast file (issue 5): a JSON list with one object per scenario,
//   {"scenario_id": str, "track_ids": [A] (str), "pred": [K][A][T][2], "probs": [K],
//    "gt": [A][T][2] (optional)}
// in the city frame, metres, focal track first. A ground-truth point may be `null` for a step
// without an observation. For convenience the reader also accepts the golden metric files'
// wrapper {"scenarios": [...]}. Unknown keys are ignored; a repeated key's last value wins.
#pragma once

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "jp/core/status.h"
#include "jp/eval/forecast.h"

namespace jp::eval {

struct ForecastReadOptions {
  std::optional<int> num_worlds;    // required K (any K >= 1 when unset)
  int num_steps = kNumFutureSteps;  // required T
  bool require_gt = false;          // every scenario must carry "gt"
};

// Parses a forecast document; `name` (e.g. the file name) starts every error message, which is
// one line naming the scenario entry, the JSON path and the cause, e.g.
//   "preds.json: [3] (scenario 'ab12...'): pred[2][1]: expected 60 steps, got 59".
// Checks: shapes, finite coordinates, probabilities in [0, 1] summing to 1 (numpy.isclose),
// unique scenario ids, unique non-empty track ids.
Expected<std::vector<Forecast>> parse_forecasts_json(std::string_view text, const std::string& name,
                                                     const ForecastReadOptions& options = {});
Expected<std::vector<Forecast>> read_forecasts_json(const std::filesystem::path& path,
                                                    const ForecastReadOptions& options = {});

// Serialises forecasts (doubles in shortest round-trip form, invalid gt steps as null). The
// forecasts must be valid (validate()); a broken one is a contract error.
std::string forecasts_to_json(std::span<const Forecast> forecasts);
// Writes atomically (temporary file + rename).
Status write_forecasts_json(const std::filesystem::path& path, std::span<const Forecast> forecasts);

}  // namespace jp::eval
