// Writes a synthetic data set in the AV2 directory layout:
//   <out>/<split>/<id>/scenario_<id>.parquet and log_map_archive_<id>.json
// for the splits train, val and test (test scenarios without future rows, as in AV2), plus
// interaction_<id>.json (interaction_label.h) for the interaction scenes of train and val.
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
  std::filesystem::path out_dir;    // created when missing; see write_dataset for a non-empty one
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
  int64_t interaction_labels = 0;  // interaction_<id>.json files written (train and val)
  double seconds = 0.0;
};

// Writes one generated scenario into split_dir/<id>/ (future removed when test_split; the
// interaction label, when the scene has one, only when not test_split).
Status write_scenario_folder(const GeneratedScenario& generated, const std::filesystem::path& split_dir,
                             bool test_split, int64_t* bytes_written = nullptr);

// The data set's record, <out>/synth.json (format jointpred-synth/1): what was asked for
// (scenarios, splits, seed, layouts, generator settings) and whether the writer finished.
inline constexpr char kDatasetManifestName[] = "synth.json";
// The identity of a data set configuration: the manifest's "config" object as canonical JSON
// text (two configurations with the same identity write the same bytes).
std::string dataset_identity(const DatasetConfig& config);
// What `dir` holds as seen by write_dataset: nothing (missing or empty but for the lock and
// temp files), a synthetic data set (its manifest's identity), or something else.
struct FolderContents {
  bool empty = true;
  bool synth_dataset = false;   // holds a readable synth.json
  std::string identity;         // its "config" identity when synth_dataset
  bool complete = false;        // its writer finished
};
Expected<FolderContents> inspect_output_folder(const std::filesystem::path& dir);

// Generates and writes the whole data set (scenario i of the seed always lands in the same split
// with the same bytes, whatever config.threads); logs the summary line at debug level.
// The output folder must be empty or missing, or hold a data set of the same identity (e.g. one
// an interrupted run left incomplete: it is written again, the same bytes). A folder that holds
// another data set or other files is refused and nothing in it is touched: a data set never
// mixes scenarios of two configurations.
Expected<DatasetSummary> write_dataset(const DatasetConfig& config);

// One line: scenarios per split and layout, tracks, rows, megabytes, time and rate.
std::string describe(const DatasetConfig& config, const DatasetSummary& summary);

}  // namespace jp::synth
