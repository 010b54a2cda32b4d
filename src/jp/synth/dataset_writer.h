// Writes a synthetic data set in the AV2 directory layout:
//   <out>/<split>/<id>/scenario_<id>.parquet and log_map_archive_<id>.json
// for the splits train, val and test (test scenarios without future rows, as in AV2).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "jp/core/status.h"
#include "jp/synth/generator.h"

namespace jp::synth {

enum class Split : uint8_t { kTrain, kVal, kTest };
inline constexpr int kNumSplits = 3;
std::string_view to_string(Split split);

struct SplitFractions {
  double train = 0.8;  // share of scenarios in train/
  double val = 0.1;    // share in val/
  double test = 0.1;   // share in test/ (future rows removed)
};

// Parses "train=0.8,val=0.1,test=0.1" (any subset; missing splits get 0; must sum to 1).
Expected<SplitFractions> parse_split_fractions(std::string_view text);
// Parses "intersection,t_junction,merge,straight" (any non-empty subset, no duplicates).
Expected<std::vector<LayoutKind>> parse_layout_list(std::string_view text);

// Scenario counts per split for n scenarios (largest remainder; sums to n). Scenario indices
// [0, train) go to train, the next `val` to val, the rest to test.
std::array<int64_t, kNumSplits> split_counts(int64_t num_scenarios, const SplitFractions& fractions);

struct DatasetConfig {
  std::filesystem::path out_dir;    // created when missing; existing scenario folders are replaced
  int64_t num_scenarios = 100;      // total over all splits
  SplitFractions splits;            // shares of train / val / test
  GeneratorConfig generator;        // seed, layouts, behaviour and observation settings
  int threads = 1;                  // parallel generation; the bytes written do not depend on it
  bool show_progress = true;        // progress bar / periodic lines on stderr

  Status validate() const;
};

struct DatasetSummary {
  std::array<int64_t, kNumSplits> scenarios_per_split = {0, 0, 0};
  std::array<int64_t, kNumLayoutKinds> scenarios_per_layout = {0, 0, 0, 0};
  int64_t rows = 0;             // parquet rows written
  int64_t tracks = 0;
  int64_t bytes = 0;            // parquet + json bytes written
  int64_t extra_attempts = 0;   // resimulations needed by the plausibility checks
  double seconds = 0.0;
};

// Writes one generated scenario into split_dir/<id>/ (future removed when test_split).
Status write_scenario_folder(const GeneratedScenario& generated, const std::filesystem::path& split_dir,
                             bool test_split, int64_t* bytes_written = nullptr);

// Generates and writes the whole data set (scenario i of the seed always lands in the same split
// with the same bytes, whatever config.threads); logs the summary line at debug level.
Expected<DatasetSummary> write_dataset(const DatasetConfig& config);

// One line: scenarios per split and layout, tracks, rows, megabytes, time and rate.
std::string describe(const DatasetConfig& config, const DatasetSummary& summary);

}  // namespace jp::synth
