#include "jp/synth/dataset_writer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>

#include "jp/av2/scenario.h"
#include "jp/av2/static_map_writer.h"
#include "jp/core/dir_lock.h"
#include "jp/core/file_util.h"
#include "jp/core/log.h"
#include "jp/core/progress.h"

namespace jp::synth {

namespace {

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  return text;
}

std::vector<std::string_view> split_list(std::string_view text) {
  std::vector<std::string_view> items;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const size_t end = comma == std::string_view::npos ? text.size() : comma;
    items.push_back(trim(text.substr(start, end - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return items;
}

}  // namespace

std::string_view to_string(Split split) {
  switch (split) {
    case Split::kTrain: return "train";
    case Split::kVal: return "val";
    case Split::kTest: return "test";
  }
  return "train";
}

Expected<SplitFractions> parse_split_fractions(std::string_view text) {
  SplitFractions out{0.0, 0.0, 0.0};
  bool seen[kNumSplits] = {false, false, false};
  for (std::string_view item : split_list(text)) {
    const size_t eq = item.find('=');
    if (eq == std::string_view::npos) {
      return Error{"--splits: expected name=fraction, got '" + std::string(item) + "'"};
    }
    const std::string_view name = trim(item.substr(0, eq));
    const std::string value(trim(item.substr(eq + 1)));
    char* end = nullptr;
    const double fraction = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(fraction) ||
        fraction < 0.0 || fraction > 1.0) {
      return Error{"--splits: bad fraction '" + value + "' for " + std::string(name)};
    }
    int index = -1;
    for (int s = 0; s < kNumSplits; ++s) {
      if (name == to_string(static_cast<Split>(s))) index = s;
    }
    if (index < 0) {
      return Error{"--splits: unknown split '" + std::string(name) + "' (valid: train, val, test)"};
    }
    if (seen[index]) return Error{"--splits: " + std::string(name) + " given twice"};
    seen[index] = true;
    (index == 0 ? out.train : index == 1 ? out.val : out.test) = fraction;
  }
  const double total = out.train + out.val + out.test;
  if (std::abs(total - 1.0) > 1e-6) {
    return Error{"--splits: fractions sum to " + std::to_string(total) + ", not 1"};
  }
  return out;
}

Expected<std::vector<LayoutKind>> parse_layout_list(std::string_view text) {
  std::vector<LayoutKind> layouts;
  for (std::string_view item : split_list(text)) {
    const auto kind = parse_layout_kind(item);
    if (!kind) {
      return Error{"--layouts: unknown layout '" + std::string(item) +
                   "' (valid: intersection, t_junction, merge, straight)"};
    }
    if (std::find(layouts.begin(), layouts.end(), *kind) != layouts.end()) {
      return Error{"--layouts: " + std::string(item) + " given twice"};
    }
    layouts.push_back(*kind);
  }
  if (layouts.empty()) return Error{"--layouts: no layout given"};
  return layouts;
}

std::array<int64_t, kNumSplits> split_counts(int64_t num_scenarios, const SplitFractions& fractions) {
  const double shares[kNumSplits] = {fractions.train, fractions.val, fractions.test};
  std::array<int64_t, kNumSplits> counts = {0, 0, 0};
  double remainders[kNumSplits];
  int64_t assigned = 0;
  for (int s = 0; s < kNumSplits; ++s) {
    const double exact = shares[s] * static_cast<double>(num_scenarios);
    counts[static_cast<size_t>(s)] = static_cast<int64_t>(std::floor(exact + 1e-9));
    remainders[s] = exact - static_cast<double>(counts[static_cast<size_t>(s)]);
    assigned += counts[static_cast<size_t>(s)];
  }
  while (assigned < num_scenarios) {
    int best = 0;
    for (int s = 1; s < kNumSplits; ++s) {
      if (remainders[s] > remainders[best] + 1e-12) best = s;
    }
    ++counts[static_cast<size_t>(best)];
    remainders[best] = -1.0;
    ++assigned;
  }
  return counts;
}

Status DatasetConfig::validate() const {
  if (out_dir.empty()) return Status::error("dataset.out_dir must be set");
  if (num_scenarios < 1) return Status::error("dataset.num_scenarios must be >= 1");
  const double total = splits.train + splits.val + splits.test;
  if (splits.train < 0 || splits.val < 0 || splits.test < 0 || std::abs(total - 1.0) > 1e-6) {
    return Status::error("dataset.splits must be >= 0 and sum to 1");
  }
  if (threads < 1 || threads > 256) return Status::error("dataset.threads must be in [1, 256]");
  return generator.validate();
}

Status write_scenario_folder(const GeneratedScenario& generated, const std::filesystem::path& split_dir,
                             bool test_split, int64_t* bytes_written) {
  const std::string& id = generated.scenario.scenario_id;
  const std::filesystem::path folder = split_dir / id;
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  if (ec) return Status::error(folder.string() + ": cannot create folder: " + ec.message());
  const std::filesystem::path parquet = folder / ("scenario_" + id + ".parquet");
  const std::filesystem::path json = folder / ("log_map_archive_" + id + ".json");
  if (test_split) {
    av2::Scenario scenario = generated.scenario;
    strip_future(scenario);
    if (Status status = av2::write_scenario(scenario, parquet); !status) return status;
  } else {
    if (Status status = av2::write_scenario(generated.scenario, parquet); !status) return status;
  }
  if (Status status = av2::write_static_map(generated.map, json); !status) return status;
  // The interaction label tells the future: train and val only.
  std::filesystem::path label;
  if (generated.interaction && !test_split) {
    label = folder / interaction_label_file_name(id);
    if (Status status = write_interaction_label(*generated.interaction, label); !status) return status;
  }
  if (bytes_written != nullptr) {
    *bytes_written = static_cast<int64_t>(std::filesystem::file_size(parquet, ec)) +
                     static_cast<int64_t>(std::filesystem::file_size(json, ec));
    if (!label.empty()) *bytes_written += static_cast<int64_t>(std::filesystem::file_size(label, ec));
  }
  return Status::ok();
}

namespace {

constexpr char kManifestFormat[] = "jointpred-synth/1";

nlohmann::json identity_json(const DatasetConfig& config) {
  const GeneratorConfig& g = config.generator;
  nlohmann::json layouts = nlohmann::json::array();
  for (const LayoutKind kind : g.layouts) layouts.push_back(std::string(to_string(kind)));
  const ObservationConfig& o = g.observation;
  return {
      {"num_scenarios", config.num_scenarios},
      {"splits", {{"train", config.splits.train}, {"val", config.splits.val}, {"test", config.splits.test}}},
      {"seed", g.seed},
      {"layouts", layouts},
      {"interaction", g.interaction},
      {"forced_outcome", g.forced_outcome},
      {"warmup_s", g.warmup_s},
      {"traffic_level", {g.min_traffic_level, g.max_traffic_level}},
      {"pedestrian_level", {g.min_pedestrian_level, g.max_pedestrian_level}},
      {"max_attempts", g.max_attempts},
      {"observation",
       {{"sensor_range_m", o.sensor_range_m}, {"position_noise_m", o.position_noise_m},
        {"range_noise_per_m", o.range_noise_per_m}, {"heading_noise_rad", o.heading_noise_rad},
        {"slow_heading_noise_rad", o.slow_heading_noise_rad},
        {"velocity_noise_mps", o.velocity_noise_mps}, {"noise_correlation", o.noise_correlation},
        {"identity_switch_rate", o.identity_switch_rate}, {"min_track_steps", o.min_track_steps}}},
  };
}

Status write_manifest(const DatasetConfig& config, bool complete) {
  const nlohmann::json manifest = {{"format", kManifestFormat},
                                   {"config", identity_json(config)},
                                   {"complete", complete}};
  return write_file_atomic(config.out_dir / kDatasetManifestName, manifest.dump(2) + "\n");
}

// "N scenarios, seed S, layouts a,b" of a manifest's config, for the refusal.
std::string describe_identity(const std::string& identity) {
  const auto j = nlohmann::json::parse(identity, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return "another configuration";
  std::string layouts;
  for (const auto& l : j.value("layouts", nlohmann::json::array())) {
    if (l.is_string()) layouts += (layouts.empty() ? "" : ",") + l.get<std::string>();
  }
  return fmt::format("{} scenarios, seed {}, {}layouts {}", j.value("num_scenarios", int64_t{0}),
                     j.value("seed", uint64_t{0}), j.value("interaction", false) ? "interaction, " : "",
                     layouts);
}

}  // namespace

std::string dataset_identity(const DatasetConfig& config) { return identity_json(config).dump(); }

Expected<FolderContents> inspect_output_folder(const std::filesystem::path& dir) {
  FolderContents contents;
  std::error_code ec;
  if (!std::filesystem::exists(dir, ec)) return contents;
  if (!std::filesystem::is_directory(dir, ec)) return Error{dir.string() + ": not a folder"};
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name == kDirLockName || name.find(".tmp.") != std::string::npos) continue;
    contents.empty = false;
    break;
  }
  if (ec) return Error{dir.string() + ": cannot list: " + ec.message()};
  const auto manifest_path = dir / kDatasetManifestName;
  if (contents.empty || !std::filesystem::exists(manifest_path, ec)) return contents;
  JP_ASSIGN_OR_RETURN(const std::string text, read_file_text(manifest_path));
  const auto manifest = nlohmann::json::parse(text, nullptr, false);
  if (manifest.is_discarded() || !manifest.is_object() ||
      manifest.value("format", std::string()) != kManifestFormat || !manifest.contains("config")) {
    return Error{manifest_path.string() + ": not a " + kManifestFormat + " manifest"};
  }
  contents.synth_dataset = true;
  contents.identity = manifest["config"].dump();
  contents.complete = manifest.value("complete", false);
  return contents;
}

Expected<DatasetSummary> write_dataset(const DatasetConfig& config) {
  if (Status status = config.validate(); !status) return status;
  const auto t0 = std::chrono::steady_clock::now();
  // Nothing of another data set is overwritten, and no scenario of it stays mixed in with ours:
  // checked before the lock (which writes .lock into the folder) and again under it.
  const auto check_folder = [&]() -> Status {
    JP_ASSIGN_OR_RETURN(const FolderContents existing, inspect_output_folder(config.out_dir));
    if (!existing.empty && !existing.synth_dataset) {
      return Status::error(config.out_dir.string() +
                           ": holds files but no synthetic data set (no synth.json); nothing "
                           "written (choose an empty or new folder)");
    }
    if (existing.synth_dataset && existing.identity != dataset_identity(config)) {
      return Status::error(config.out_dir.string() + ": holds another synthetic data set (" +
                           describe_identity(existing.identity) +
                           "); nothing written (choose an empty or new folder, or remove it)");
    }
    return Status::ok();
  };
  if (Status status = check_folder(); !status) return status;
  // One writer per data set folder (a caller that locked it already shares the lock).
  JP_ASSIGN_OR_RETURN(const DirLock lock, DirLock::acquire(config.out_dir, "synthetic data set"));
  if (Status status = check_folder(); !status) return status;
  if (Status status = write_manifest(config, false); !status) return status;
  const ScenarioGenerator generator(config.generator);
  const auto counts = split_counts(config.num_scenarios, config.splits);
  std::error_code ec;
  for (int s = 0; s < kNumSplits; ++s) {
    if (counts[static_cast<size_t>(s)] == 0) continue;
    const auto dir = config.out_dir / std::string(to_string(static_cast<Split>(s)));
    std::filesystem::create_directories(dir, ec);
    if (ec) return Error{dir.string() + ": cannot create folder: " + ec.message()};
  }
  auto split_of = [&](int64_t index) {
    if (index < counts[0]) return Split::kTrain;
    if (index < counts[0] + counts[1]) return Split::kVal;
    return Split::kTest;
  };

  DatasetSummary summary;
  std::mutex mutex;
  std::string first_error;
  std::atomic<int64_t> next{0};
  std::atomic<bool> failed{false};
  std::optional<Progress> progress;
  if (config.show_progress) progress.emplace("synth", config.num_scenarios);
  auto worker = [&] {
    while (!failed.load()) {
      const int64_t index = next.fetch_add(1);
      if (index >= config.num_scenarios) break;
      const Split split = split_of(index);
      GeneratedScenario generated;
      try {
        generated = generator.generate(index);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mutex);
        if (first_error.empty()) first_error = e.what();
        failed = true;
        break;
      }
      int64_t bytes = 0;
      const Status status = write_scenario_folder(
          generated, config.out_dir / std::string(to_string(split)), split == Split::kTest, &bytes);
      std::lock_guard<std::mutex> lock(mutex);
      if (!status) {
        if (first_error.empty()) first_error = status.message();
        failed = true;
        break;
      }
      ++summary.scenarios_per_split[static_cast<size_t>(split)];
      ++summary.scenarios_per_layout[static_cast<size_t>(generated.layout)];
      summary.bytes += bytes;
      summary.extra_attempts += generated.attempts - 1;
      if (generated.interaction && split != Split::kTest) ++summary.interaction_labels;
      for (const av2::Track& track : generated.scenario.tracks) {
        if (split == Split::kTest && track.states.front().timestep >= av2::kNumObservedSteps) continue;
        ++summary.tracks;
        for (const av2::ObjectState& state : track.states) {
          if (split != Split::kTest || state.timestep < av2::kNumObservedSteps) ++summary.rows;
        }
      }
      if (progress) progress->advance();
    }
  };
  const int threads = static_cast<int>(std::min<int64_t>(config.threads, config.num_scenarios));
  if (threads <= 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (auto& thread : pool) thread.join();
  }
  if (progress) progress->finish();
  if (!first_error.empty()) return Error{first_error};
  if (Status status = write_manifest(config, true); !status) return status;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  log::debug("{}", describe(config, summary));
  return summary;
}

std::string describe(const DatasetConfig& config, const DatasetSummary& summary) {
  const int64_t total = summary.scenarios_per_split[0] + summary.scenarios_per_split[1] +
                        summary.scenarios_per_split[2];
  const std::string labels =
      summary.interaction_labels > 0 ? fmt::format(", {} interaction labels", summary.interaction_labels) : "";
  return fmt::format(
      "synth: wrote {} scenarios to {} (train {}, val {}, test {}; intersection {}, t_junction {}, "
      "merge {}, straight {}; {} tracks, {} rows{}, {:.1f} MB) in {:.1f} s ({:.0f} scenarios/s)",
      total, config.out_dir.string(), summary.scenarios_per_split[0], summary.scenarios_per_split[1],
      summary.scenarios_per_split[2], summary.scenarios_per_layout[0], summary.scenarios_per_layout[1],
      summary.scenarios_per_layout[2], summary.scenarios_per_layout[3], summary.tracks, summary.rows, labels,
      static_cast<double>(summary.bytes) / 1e6, summary.seconds,
      static_cast<double>(total) / std::max(summary.seconds, 1e-9));
}

}  // namespace jp::synth
