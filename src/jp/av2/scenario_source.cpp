#include "jp/av2/scenario_source.h"

#include "jp/core/log.h"

namespace jp::av2 {

Expected<ScenarioSource> ScenarioSource::open(const std::filesystem::path& root, Options options) {
  JP_ASSIGN_OR_RETURN(DatasetIndex index, discover_dataset(root));
  ScenarioSource source;
  source.files_ = std::move(index.scenarios);
  if (options.max_scenarios > 0 && source.size() > options.max_scenarios) {
    source.files_.resize(static_cast<size_t>(options.max_scenarios));
  }
  source.skipped_ = std::move(index.skipped);
  source.discovered_skipped_ = static_cast<int64_t>(source.skipped_.size());
  return source;
}

Expected<LoadedScenario> ScenarioSource::load(int64_t i) const {
  JP_CHECK(i >= 0 && i < size(), "ScenarioSource::load: index ", i, " out of range");
  return load_scenario(files_[static_cast<size_t>(i)]);
}

void ScenarioSource::skip(int64_t i, const std::string& reason) {
  JP_CHECK(i >= 0 && i < size(), "ScenarioSource::skip: index ", i, " out of range");
  const auto& files = files_[static_cast<size_t>(i)];
  log::warn("skipping {}: {}", files.scenario_id, reason);
  skipped_.push_back({files.dir, reason});
}

Status ScenarioSource::for_each(const std::function<Status(int64_t, LoadedScenario&)>& fn) {
  for (int64_t i = 0; i < size(); ++i) {
    auto loaded = load(i);
    if (!loaded) {
      skip(i, loaded.error());
      continue;
    }
    ++loaded_;
    const size_t skipped_before = skipped_.size();
    JP_RETURN_IF_ERROR(fn(i, *loaded));
    if (skipped_.size() > skipped_before) --loaded_;  // fn skip()ped it
  }
  return {};
}

std::string ScenarioSource::summary() const {
  const int64_t total = size() + discovered_skipped_;
  std::string text = std::to_string(loaded_) + " of " + std::to_string(total) + " scenarios";
  if (!skipped_.empty()) {
    text += " (" + std::to_string(skipped_.size()) + " skipped; first: " +
            skipped_.front().path.string() + ": " + skipped_.front().error + ")";
  }
  return text;
}

}  // namespace jp::av2
