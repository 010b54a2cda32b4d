// `jointpred demo [--out DIR] [--scenarios N] [--seed S] [--threads N]`: the README's main
// command. Runs the pipeline end to end on a small synthetic data set, in process:
//   1. synth    generate N AV2-format scenarios into DIR/data (train / val / test)
//   2. inspect  load every scenario back through the AV2 reader and total what is there
// and prints a short report. Each stage is one function over the shared DemoContext; later
// stages (preprocess, train, evaluate, render) append themselves to demo_stages().
#include <array>
#include <charconv>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/av2/scenario_summary.h"
#include "jp/cli/command.h"
#include "jp/core/log.h"
#include "jp/synth/dataset_writer.h"

namespace jp::cli {

namespace {

struct DemoOptions {
  std::string out = "demo-out";  // working folder; the data set goes to <out>/data
  std::string scenarios = "40";  // synthetic scenarios over train / val / test
  std::string seed = "1";
  std::string threads = "1";
};

// What the stages share: options in, each stage's results out for the ones after it.
struct DemoContext {
  std::filesystem::path work_dir;
  std::filesystem::path data_dir;  // <work_dir>/data, the AV2 tree
  int64_t num_scenarios = 40;
  uint64_t seed = 1;
  int threads = 1;
  synth::DatasetSummary synth_summary;  // filled by the synth stage
};

struct DemoStage {
  const char* name;
  // Runs the stage; returns the report lines (indented under the stage name). Throws
  // CommandError on a failure, which ends the demo with one line.
  std::function<std::vector<std::string>(DemoContext&)> run;
};

std::vector<std::string> run_synth_stage(DemoContext& context) {
  synth::DatasetConfig config;
  config.out_dir = context.data_dir;
  config.num_scenarios = context.num_scenarios;
  config.generator.seed = context.seed;
  config.threads = context.threads;
  config.show_progress = false;
  const auto summary = synth::write_dataset(config);
  if (!summary) throw CommandError("demo: " + summary.error());
  context.synth_summary = *summary;
  const auto& s = *summary;
  return {
      fmt::format("{} scenarios in {} (train {}, val {}, test {})", context.num_scenarios,
                  context.data_dir.string(), s.scenarios_per_split[0], s.scenarios_per_split[1],
                  s.scenarios_per_split[2]),
      fmt::format("layouts: intersection {}, t_junction {}, merge {}, straight {}",
                  s.scenarios_per_layout[0], s.scenarios_per_layout[1], s.scenarios_per_layout[2],
                  s.scenarios_per_layout[3]),
      fmt::format("{} tracks, {} rows, {:.1f} MB", s.tracks, s.rows,
                  static_cast<double>(s.bytes) / 1e6),
  };
}

std::vector<std::string> run_inspect_stage(DemoContext& context) {
  const auto index = av2::discover_dataset(context.data_dir);
  if (!index) throw CommandError("demo: " + index.error());
  std::vector<av2::SkippedScenario> skipped = index->skipped;
  std::array<int64_t, av2::kNumObjectTypes> tracks_by_type{};
  std::array<int64_t, av2::kNumTrackCategories> tracks_by_category{};
  int64_t loaded = 0, tracks = 0, rows = 0, future_rows = 0, lanes = 0, intersection_lanes = 0;
  int64_t crossings = 0, with_future = 0;
  for (const av2::ScenarioFiles& files : index->scenarios) {
    auto scenario = av2::load_scenario(files);
    if (!scenario) {
      log::warn("skipping {}", scenario.error());
      skipped.push_back({files.dir, scenario.error()});
      continue;
    }
    const av2::ScenarioSummary s = av2::summarize(scenario->scenario, scenario->map);
    ++loaded;
    tracks += s.num_tracks;
    rows += s.num_rows;
    future_rows += s.num_future_rows;
    with_future += s.has_future;
    lanes += s.num_lane_segments;
    intersection_lanes += s.num_intersection_lanes;
    crossings += s.num_pedestrian_crossings;
    for (int t = 0; t < av2::kNumObjectTypes; ++t) tracks_by_type[t] += s.tracks_by_object_type[t];
    for (int c = 0; c < av2::kNumTrackCategories; ++c)
      tracks_by_category[c] += s.tracks_by_category[c];
  }
  if (loaded == 0)
    throw CommandError("demo: no scenario under " + context.data_dir.string() + " could be loaded");
  std::string types;
  for (int t = 0; t < av2::kNumObjectTypes; ++t) {
    if (tracks_by_type[t] == 0) continue;
    types += fmt::format("{}{} {}", types.empty() ? "" : ", ",
                         av2::to_string(static_cast<av2::ObjectType>(t)), tracks_by_type[t]);
  }
  std::vector<std::string> lines = {
      fmt::format(
          "{} scenarios loaded, {} skipped; {} with future rows (train/val), {} without (test)",
          loaded, skipped.size(), with_future, loaded - with_future),
      fmt::format("{} tracks (focal {}, scored {}, unscored {}, fragments {}), {} rows ({} future)",
                  tracks, tracks_by_category[3], tracks_by_category[2], tracks_by_category[1],
                  tracks_by_category[0], rows, future_rows),
      "tracks by type: " + types,
      fmt::format("map: {} lane segments ({} in intersections), {} pedestrian crossings", lanes,
                  intersection_lanes, crossings),
  };
  for (const auto& s : skipped) lines.push_back("skipped " + s.path.string() + ": " + s.error);
  return lines;
}

// The demo's stages in order. Later pipeline stages are appended here.
std::vector<DemoStage> demo_stages() {
  return {
      {"synth", run_synth_stage},
      {"inspect", run_inspect_stage},
  };
}

template <typename T>
T parse_number_option(const char* name, const std::string& text, T lo, T hi) {
  T value{};
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || value < lo ||
      value > hi) {
    throw CommandError(
        fmt::format("demo: {}: expected a whole number in [{}, {}], got '{}'", name, lo, hi, text));
  }
  return value;
}

int run_demo(const DemoOptions& options) {
  if (options.out.empty()) throw CommandError("demo: --out DIR is required");
  DemoContext context;
  context.work_dir = options.out;
  context.data_dir = context.work_dir / "data";
  context.num_scenarios = parse_number_option<int64_t>("--scenarios", options.scenarios, 1, 100000);
  context.seed = parse_number_option<uint64_t>("--seed", options.seed, 0, UINT64_MAX);
  context.threads = parse_number_option<int>("--threads", options.threads, 1, 256);

  std::printf("jointpred demo in %s\n", context.work_dir.string().c_str());
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<DemoStage> stages = demo_stages();
  for (size_t i = 0; i < stages.size(); ++i) {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<std::string> lines = stages[i].run(context);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("[%zu/%zu] %s (%.1f s)\n", i + 1, stages.size(), stages[i].name, seconds);
    for (const std::string& line : lines) std::printf("      %s\n", line.c_str());
    std::fflush(stdout);
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("demo finished in %.1f s; inspect the data with: jointpred inspect %s\n", total,
              context.data_dir.string().c_str());
  return 0;
}

}  // namespace

Command add_demo_command(CLI::App& root) {
  auto options = std::make_shared<DemoOptions>();
  Command command;
  command.app = root.add_subcommand(
      "demo", "Run the pipeline end to end on a small synthetic data set written to DIR/data");
  command.app->add_option("--out", options->out, "working folder (the data set goes to DIR/data)")
      ->capture_default_str();
  command.app->add_option("--scenarios", options->scenarios, "synthetic scenarios to generate")
      ->capture_default_str();
  command.app->add_option("--seed", options->seed, "generator seed")->capture_default_str();
  command.app->add_option("--threads", options->threads, "generation threads")
      ->capture_default_str();
  command.run = [options] { return run_demo(*options); };
  return command;
}

}  // namespace jp::cli
