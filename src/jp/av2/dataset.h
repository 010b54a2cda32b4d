// Discovery and loading of AV2 scenario folders: a tree in the AV2 layout
// (`<root>/<split>/<scenario_id>/{scenario_<id>.parquet, log_map_archive_<id>.json}`), a split
// folder, a single scenario folder, or a scenario parquet file. A folder whose files are
// missing or broken is reported with the reason and skipped, never fatal for the data set.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "jp/av2/scenario.h"
#include "jp/av2/static_map.h"
#include "jp/core/status.h"

namespace jp::av2 {

struct ScenarioFiles {
  std::string scenario_id;              // from the folder / file name
  std::string split;                    // "train", "val" or "test" from the parent folder, else empty
  std::filesystem::path dir;
  std::filesystem::path scenario_path;  // scenario_<id>.parquet
  std::filesystem::path map_path;       // log_map_archive_<id>.json
};

struct SkippedScenario {
  std::filesystem::path path;
  std::string error;  // one line, names the file and the cause
};

struct DatasetIndex {
  std::vector<ScenarioFiles> scenarios;  // sorted by path
  std::vector<SkippedScenario> skipped;  // folders that look like scenarios but are incomplete
};

// Finds scenarios under `root` (at most three folder levels down). Errors only when `root`
// itself is unusable (missing, unreadable, or holds no scenario at all).
Expected<DatasetIndex> discover_dataset(const std::filesystem::path& root);

struct LoadedScenario {
  ScenarioFiles files;
  Scenario scenario;
  StaticMap map;
};

// Loads both files and checks that the scenario id in the parquet matches the file names.
Expected<LoadedScenario> load_scenario(const ScenarioFiles& files);
// The scenario file alone (no map), with the same id check: what `eval` reads ground truth from.
Expected<Scenario> load_scenario_file(const ScenarioFiles& files);

}  // namespace jp::av2
