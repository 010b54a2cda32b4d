#include "jp/av2/dataset.h"

#include <algorithm>
#include <cctype>
#include <system_error>

namespace jp::av2 {

namespace {

namespace fs = std::filesystem;

constexpr std::string_view kScenarioPrefix = "scenario_";
constexpr std::string_view kScenarioSuffix = ".parquet";
constexpr std::string_view kMapPrefix = "log_map_archive_";
constexpr std::string_view kMapSuffix = ".json";
constexpr int kMaxDepth = 3;

// The id in "scenario_<id>.parquet", or empty.
std::string scenario_id_of(const fs::path& file) {
  const std::string name = file.filename().string();
  if (name.size() <= kScenarioPrefix.size() + kScenarioSuffix.size() ||
      !name.starts_with(kScenarioPrefix) || !name.ends_with(kScenarioSuffix)) {
    return {};
  }
  return name.substr(kScenarioPrefix.size(),
                     name.size() - kScenarioPrefix.size() - kScenarioSuffix.size());
}

bool looks_like_scenario_id(const std::string& name) {
  // AV2 ids are 36-character UUIDs; SIMPL's preprocessing skips other folder names too.
  if (name.size() != 36) return false;
  for (size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    const bool dash = (i == 8 || i == 13 || i == 18 || i == 23);
    if (dash ? c != '-' : !std::isxdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

// Examines one folder: a scenario folder (holds a scenario parquet), or not.
// Returns true if it was a scenario folder (found or skipped).
bool examine_folder(const fs::path& dir, DatasetIndex* index) {
  std::error_code ec;
  std::vector<fs::path> parquets;
  bool has_map = false;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    std::error_code type_ec;
    if (!entry.is_regular_file(type_ec)) continue;
    const std::string name = entry.path().filename().string();
    if (!scenario_id_of(entry.path()).empty()) parquets.push_back(entry.path());
    if (name.starts_with(kMapPrefix) && name.ends_with(kMapSuffix)) has_map = true;
  }
  if (ec) {
    index->skipped.push_back({dir, dir.string() + ": cannot list folder: " + ec.message()});
    return true;
  }
  const std::string folder_name = dir.filename().string();
  if (parquets.empty()) {
    if (looks_like_scenario_id(folder_name)) {
      index->skipped.push_back(
          {dir, (dir / ("scenario_" + folder_name + ".parquet")).string() + ": missing"});
      return true;
    }
    if (has_map) {
      index->skipped.push_back({dir, dir.string() + ": map file without a scenario parquet"});
      return true;
    }
    return false;
  }
  if (parquets.size() > 1) {
    index->skipped.push_back(
        {dir, dir.string() + ": " + std::to_string(parquets.size()) + " scenario parquets in one folder"});
    return true;
  }
  ScenarioFiles files;
  files.scenario_path = parquets.front();
  files.scenario_id = scenario_id_of(files.scenario_path);
  files.dir = dir;
  // The AV2 layout is <split>/<scenario_id>/; only the three AV2 split names count as a split.
  if (dir.has_parent_path()) {
    const std::string parent = dir.parent_path().filename().string();
    if (parent == "train" || parent == "val" || parent == "test") files.split = parent;
  }
  files.map_path = dir / (std::string(kMapPrefix) + files.scenario_id + std::string(kMapSuffix));
  if (!fs::is_regular_file(files.map_path, ec)) {
    index->skipped.push_back({dir, files.map_path.string() + ": missing"});
    return true;
  }
  index->scenarios.push_back(std::move(files));
  return true;
}

void walk(const fs::path& dir, int depth, DatasetIndex* index) {
  if (examine_folder(dir, index) || depth >= kMaxDepth) return;
  std::error_code ec;
  std::vector<fs::path> children;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    std::error_code type_ec;
    if (entry.is_directory(type_ec)) children.push_back(entry.path());
  }
  std::sort(children.begin(), children.end());
  for (const auto& child : children) walk(child, depth + 1, index);
}

}  // namespace

Expected<DatasetIndex> discover_dataset(const fs::path& root) {
  std::error_code ec;
  const auto status = fs::status(root, ec);
  if (ec || !fs::exists(status)) return Error{root.string() + ": no such file or folder"};
  DatasetIndex index;
  if (fs::is_regular_file(status)) {
    if (scenario_id_of(root).empty()) {
      return Error{root.string() + ": not a scenario_<id>.parquet file or a folder"};
    }
    const fs::path dir = root.has_parent_path() ? root.parent_path() : fs::path(".");
    examine_folder(dir, &index);
    // Keep only the named file's scenario.
    std::erase_if(index.scenarios, [&](const ScenarioFiles& f) {
      return f.scenario_path.filename() != root.filename();
    });
  } else {
    walk(root, 0, &index);
  }
  if (index.scenarios.empty() && index.skipped.empty()) {
    return Error{root.string() + ": no AV2 scenario found (expected scenario_<id>.parquet files)"};
  }
  std::sort(index.scenarios.begin(), index.scenarios.end(),
            [](const ScenarioFiles& a, const ScenarioFiles& b) { return a.dir < b.dir; });
  return index;
}

Expected<Scenario> load_scenario_file(const ScenarioFiles& files) {
  JP_ASSIGN_OR_RETURN(Scenario scenario, Scenario::load(files.scenario_path));
  if (scenario.scenario_id != files.scenario_id) {
    return Error{files.scenario_path.string() + ": scenario_id '" + scenario.scenario_id +
                 "' does not match the file name"};
  }
  return scenario;
}

Expected<LoadedScenario> load_scenario(const ScenarioFiles& files) {
  LoadedScenario loaded;
  loaded.files = files;
  JP_ASSIGN_OR_RETURN(loaded.scenario, load_scenario_file(files));
  JP_ASSIGN_OR_RETURN(loaded.map, StaticMap::load(files.map_path));
  if (loaded.map.lane_segments().empty()) {
    return Error{files.map_path.string() + ": map has no lane segments"};
  }
  return loaded;
}

}  // namespace jp::av2
