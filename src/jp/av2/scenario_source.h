// One way to walk an AV2 data set, for every command that does (predict, eval, experiment, demo,
// inspect): discover a tree, a split folder, a scenario folder or a scenario file
// (discover_dataset), load each scenario with its map, skip a broken one with its reason (logged
// as a warning and kept), and count, so that a summary can say what its numbers cover.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/core/status.h"

namespace jp::av2 {

struct ScenarioSourceOptions {
  int64_t max_scenarios = 0;  // the first N discovered; 0: all
};

class ScenarioSource {
 public:
  using Options = ScenarioSourceOptions;

  // Errors only when `root` itself is unusable (discover_dataset).
  static Expected<ScenarioSource> open(const std::filesystem::path& root, Options options = {});

  // The scenarios to load, in discovery order (after max_scenarios).
  const std::vector<ScenarioFiles>& files() const { return files_; }
  int64_t size() const { return static_cast<int64_t>(files_.size()); }

  // Scenario i with its map. Thread-safe; records nothing (see skip()).
  Expected<LoadedScenario> load(int64_t i) const;
  // Records scenario i as skipped with `reason` (logged once as a warning).
  void skip(int64_t i, const std::string& reason);
  // Loads every scenario in order and calls `fn` with each that loads; a broken one is
  // skipped and recorded, and `fn` may skip() the one it is given. An error from `fn` stops the
  // walk and is returned.
  Status for_each(const std::function<Status(int64_t i, LoadedScenario&)>& fn);

  // What was skipped so far: the folders discovery found incomplete, then the scenarios that
  // failed to load or were skip()ped, in order.
  const std::vector<SkippedScenario>& skipped() const { return skipped_; }
  int64_t num_loaded() const { return loaded_; }  // for_each's scenarios that were not skipped
  // "N of M scenarios" and, with skips, "(K skipped; first: <path>: <reason>)".
  std::string summary() const;

 private:
  std::vector<ScenarioFiles> files_;
  std::vector<SkippedScenario> skipped_;
  int64_t discovered_skipped_ = 0;
  int64_t loaded_ = 0;
};

}  // namespace jp::av2
