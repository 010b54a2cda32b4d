// `jointpred demo [--out DIR] [--scenarios N] [--seed S] [--preset P] [--threads N] [--epochs N]`:
// the README's main command. Runs the pipeline end to end on a synthetic data set, in process:
//   1. synth    generate N AV2-format scenarios into DIR/data (train / val / test), by default
//               the interaction benchmark (docs/synth.md)
//   2. inspect  load every scenario back through the AV2 reader and total what is there
//   3. train    (torch builds) a small SIMPL (the embedded configs/demo.yaml) on train/, DIR/run
//   4. evaluate (torch builds) predict val/ and score it: marginal recombination vs naive worlds
//               vs constant velocity, with the scene consistency of the interaction scenes
//   5. render   (torch + render builds) the predicted worlds of an interaction scene and the
//               training curves as PNG figures
// and prints a short report that ends with how the model compares with constant velocity. Each stage is one function over the shared DemoContext; later
// stages (preprocess, train, evaluate, render) append themselves to demo_stages().
#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/av2/scenario_source.h"
#include "jp/av2/scenario_summary.h"
#include "jp/cli/command.h"
#include "jp/core/dir_lock.h"
#include "jp/core/log.h"
#include "jp/synth/dataset_writer.h"
#ifdef JP_WITH_TORCH
#include "jp/data/cache_builder.h"
#include "jp/eval/forecast_json.h"
#include "jp/eval/metrics.h"
#include "jp/predict/predict_dataset.h"
#include "jp/predict/predictor.h"
#include "jp/eval/consistency.h"
#include "jp/train/embedded_configs.h"
#include "jp/train/trainer.h"
#endif
#if defined(JP_WITH_TORCH) && defined(JP_WITH_RENDER)
#include "jp/render/curve_plot.h"
#include "jp/render/run_history.h"
#include "jp/render/scene_figure.h"
#endif

namespace jp::cli {

namespace {

constexpr int64_t kDefaultScenarios = 600;  // configs/demo.yaml's recipe is chosen for this size

struct DemoOptions {
  std::string out = "demo-out";     // working folder; the data set goes to <out>/data
  std::string scenarios = std::to_string(kDefaultScenarios);  // over train / val / test
  std::string seed = "1";
  std::string preset = "interaction";  // synth preset
  std::string threads;              // empty: 1 for torch, one worker per core for synth / preprocess
  std::string epochs;               // training epochs (torch builds); empty: configs/demo.yaml's
};

// What the stages share: options in, each stage's results out for the ones after it.
struct DemoContext {
  std::filesystem::path work_dir;
  std::filesystem::path data_dir;  // <work_dir>/data, the AV2 tree
  int64_t num_scenarios = kDefaultScenarios;  // --scenarios
  uint64_t seed = 1;
  std::string preset = "interaction";
  int threads = 1;       // torch + OpenBLAS threads (training, prediction)
  int job_threads = 1;   // workers of the whole-scenario jobs (generation, preprocessing)
  synth::DatasetSummary synth_summary;  // filled by the synth stage
  int64_t epochs = 0;                   // training epochs (torch builds); 0: the config's
  std::filesystem::path run_dir;        // <work_dir>/run, filled by the train stage
#ifdef JP_WITH_TORCH
  std::vector<eval::Forecast> recombined;  // val forecasts (recombination), evaluate stage
  std::vector<std::string> verdict;        // the closing lines: the model against the baseline
#endif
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
  auto generator = synth::preset_config(context.preset, context.seed);
  if (!generator) throw CommandError("demo: --preset: " + generator.error());
  config.generator = std::move(*generator);
  config.threads = context.job_threads;
  config.show_progress = false;
  // The demo's own data set of an earlier demo with other settings is replaced; anything else in
  // DIR/data is refused by write_dataset, untouched.
  auto existing = synth::inspect_output_folder(context.data_dir);
  if (!existing) throw CommandError("demo: " + existing.error());
  if (existing->synth_dataset && existing->identity != synth::dataset_identity(config)) {
    std::error_code ec;
    std::filesystem::remove_all(context.data_dir, ec);
    if (ec) throw CommandError("demo: cannot remove " + context.data_dir.string() + ": " + ec.message());
  }
  const auto summary = synth::write_dataset(config);
  if (!summary) throw CommandError("demo: " + summary.error());
  context.synth_summary = *summary;
  const auto& s = *summary;
  return {
      fmt::format("{} scenarios ({} preset) in {} (train {}, val {}, test {}; {} interaction labels)",
                  context.num_scenarios, context.preset, context.data_dir.string(),
                  s.scenarios_per_split[0], s.scenarios_per_split[1], s.scenarios_per_split[2],
                  s.interaction_labels),
      fmt::format("layouts: intersection {}, t_junction {}, merge {}, straight {}",
                  s.scenarios_per_layout[0], s.scenarios_per_layout[1], s.scenarios_per_layout[2],
                  s.scenarios_per_layout[3]),
      fmt::format("{} tracks, {} rows, {:.1f} MB", s.tracks, s.rows,
                  static_cast<double>(s.bytes) / 1e6),
  };
}

std::vector<std::string> run_inspect_stage(DemoContext& context) {
  auto source = av2::ScenarioSource::open(context.data_dir);
  if (!source) throw CommandError("demo: " + source.error());
  std::array<int64_t, av2::kNumObjectTypes> tracks_by_type{};
  std::array<int64_t, av2::kNumTrackCategories> tracks_by_category{};
  int64_t loaded = 0, tracks = 0, rows = 0, future_rows = 0, lanes = 0, intersection_lanes = 0;
  int64_t crossings = 0, with_future = 0;
  Status walked = source->for_each([&](int64_t, av2::LoadedScenario& scenario) -> Status {
    const av2::ScenarioSummary s = av2::summarize(scenario.scenario, scenario.map);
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
    return {};
  });
  if (!walked) throw CommandError("demo: " + walked.message());
  const std::vector<av2::SkippedScenario>& skipped = source->skipped();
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

#ifdef JP_WITH_TORCH
// The demo's recipe, configs/demo.yaml as embedded in the binary (so that the demo runs from any
// folder, whatever files lie in it), with the seed, threads and epochs of the command line.
train::TrainConfig demo_train_config(const DemoContext& context) {
  const train::EmbeddedConfig* recipe = nullptr;
  for (const auto& c : train::embedded_configs()) {
    if (std::string_view(c.name) == "demo.yaml") recipe = &c;
  }
  if (recipe == nullptr) throw CommandError("demo: configs/demo.yaml is not embedded in this build");
  std::vector<std::string> overrides = {"run.seed=" + std::to_string(context.seed),
                                        "run.threads=" + std::to_string(context.threads)};
  if (context.epochs > 0) overrides.push_back("run.epochs=" + std::to_string(context.epochs));
  auto config = train::load_train_config_text(recipe->text, "configs/demo.yaml (embedded)", overrides);
  if (!config) throw CommandError("demo: " + config.error());
  return *config;
}

std::vector<std::string> run_train_stage(DemoContext& context) {
  context.run_dir = context.work_dir / "run";
  std::error_code ec;
  std::filesystem::remove_all(context.run_dir, ec);  // a demo always starts a fresh run
  const auto data_root = context.data_dir;
  data::CacheBuildOptions cache_options;
  cache_options.show_progress = false;
  cache_options.threads = context.job_threads;
  train::Trainer::Data data;
  for (const char* split : {"train", "val"}) {
    auto index = av2::discover_dataset(data_root / split);
    if (!index) throw CommandError("demo: " + index.error());
    const auto cache = context.run_dir / "cache" / split;
    auto built = data::build_scene_cache(*index, cache, cache_options);
    if (!built) throw CommandError("demo: " + built.error());
    (std::string(split) == "train" ? data.train_cache : data.val_cache) = cache;
  }
  const train::TrainConfig config = demo_train_config(context);
  auto trainer = train::Trainer::create(config, data, context.run_dir, false);
  if (!trainer) throw CommandError("demo: " + trainer.error());
  auto summary = (*trainer)->run();
  if (!summary) throw CommandError("demo: " + summary.error());
  const auto& first = summary->history.front();
  const auto& last = summary->history.back();
  context.epochs = config.run.epochs;
  double seconds = 0.0;
  for (const auto& r : summary->history) seconds += r.train_seconds;
  return {
      fmt::format("SIMPL D={}, {} SFT layer{}, K={}, {} epochs on {} scenes in {:.0f} s -> {}",
                  config.model.d_embed, config.model.n_scene_layer,
                  config.model.n_scene_layer == 1 ? "" : "s", config.model.num_modes,
                  config.run.epochs, last.train_scenes, seconds, context.run_dir.string()),
      fmt::format("train loss {:.3f} -> {:.3f}; val brier-minFDE6 {:.3f} -> {:.3f}",
                  first.train_loss, last.train_loss, first.val.brier_fde_k, last.val.brier_fde_k),
  };
}

// One report line of a scored forecast set, with the scene consistency when there are labels.
std::string metrics_line(const char* name, const eval::AggregateMetrics& m,
                         const eval::AggregateConsistency& c) {
  std::string line = fmt::format(
      "{:<20} minSADE {:6.3f}  minSFDE {:6.3f}  actorMR {:.3f}  actorCR {:.3f} | focal minFDE "
      "{:6.3f}",
      name, m.min_sade, m.min_sfde, m.actor_mr, m.actor_cr, m.min_fde);
  if (c.num_scenarios > 0) {
    line += fmt::format(" | contradictory worlds {:.3f}, best world's order right {:.3f}",
                        c.contradictory_world_share, c.best_world_true_rate);
  }
  return line;
}

std::vector<std::string> run_evaluate_stage(DemoContext& context) {
  auto index = av2::discover_dataset(context.data_dir / "val");
  if (!index) throw CommandError("demo: " + index.error());
  auto labels = eval::read_interaction_outcomes(*index);
  if (!labels) throw CommandError("demo: " + labels.error());
  const auto score = [&](const std::vector<eval::Forecast>& forecasts) {
    auto metrics = eval::evaluate_forecasts(forecasts);
    if (!metrics) throw CommandError("demo: " + metrics.error());
    auto consistency = eval::evaluate_consistency(forecasts, metrics->scenarios, *labels);
    if (!consistency) throw CommandError("demo: " + consistency.error());
    return std::pair{metrics->aggregate, *consistency};
  };
  std::vector<std::string> lines;
  eval::AggregateMetrics recombined{};
  for (const auto assembly : {joint::WorldAssembly::kRecombine, joint::WorldAssembly::kNaive}) {
    predict::PredictOptions options;
    options.checkpoint = context.run_dir / train::kLastCheckpointName;
    options.data = context.data_dir / "val";
    options.worlds = assembly;
    options.threads = context.threads;
    options.show_progress = false;
    auto predicted = predict::predict_dataset(options);
    if (!predicted) throw CommandError("demo: " + predicted.error());
    const auto file = context.work_dir / fmt::format("predictions_{}.json", joint::to_string(assembly));
    if (Status status = eval::write_forecasts_json(file, predicted->forecasts); !status) {
      throw CommandError("demo: " + status.message());
    }
    const auto [m, c] = score(predicted->forecasts);
    if (assembly == joint::WorldAssembly::kRecombine) {
      context.recombined = predicted->forecasts;
      recombined = m;
    }
    lines.push_back(metrics_line(
        assembly == joint::WorldAssembly::kRecombine ? "SIMPL, recombined" : "SIMPL, naive worlds",
        m, c));
  }
  // The constant-velocity baseline on the same scenes.
  std::vector<eval::Forecast> cv;
  for (const auto& files : index->scenarios) {
    auto scenario = av2::load_scenario_file(files);
    if (scenario && scenario->has_future()) cv.push_back(predict::constant_velocity_forecast(*scenario));
  }
  const auto [base, base_c] = score(cv);
  lines.push_back(metrics_line("constant velocity", base, base_c));
  lines.push_back(fmt::format("({} val scenarios, K = 6 worlds; constant velocity: one world; "
                              "predictions -> {})",
                              recombined.num_scenarios, context.work_dir.string()));
  // The verdict: SIMPL with marginal recombination (the paper's model (1)) against the baseline.
  const auto ratio = [](double a, double b) { return b > 0 ? a / b : 0.0; };
  const bool beats = recombined.min_sfde < base.min_sfde && recombined.min_sade < base.min_sade &&
                     recombined.min_fde < base.min_fde;
  context.verdict = {
      fmt::format("SIMPL (recombined worlds) / constant velocity: minSFDE {:.2f}x, minSADE {:.2f}x, "
                  "focal minFDE {:.2f}x",
                  ratio(recombined.min_sfde, base.min_sfde), ratio(recombined.min_sade, base.min_sade),
                  ratio(recombined.min_fde, base.min_fde)),
      beats ? "the trained model beats constant velocity on all three"
            : "the trained model does NOT beat constant velocity on all three (train longer: "
              "--epochs, --scenarios)"};
  return lines;
}
#endif

#if defined(JP_WITH_TORCH) && defined(JP_WITH_RENDER)
std::vector<std::string> run_render_stage(DemoContext& context) {
  if (context.recombined.empty()) throw CommandError("demo: no forecasts to draw");
  // The interaction scene (any val scene when there are no labels) whose worlds differ most.
  auto val_index = av2::discover_dataset(context.data_dir / "val");
  if (!val_index) throw CommandError("demo: " + val_index.error());
  auto labels = eval::read_interaction_outcomes(*val_index);
  if (!labels) throw CommandError("demo: " + labels.error());
  const eval::Forecast* chosen = eval::most_spread_forecast(context.recombined, *labels);
  const bool labelled = labels->count(chosen->scenario_id) > 0;
  auto index = av2::discover_dataset(context.data_dir / "val" / chosen->scenario_id);
  if (!index) throw CommandError("demo: " + index.error());
  auto loaded = av2::load_scenario(index->scenarios.front());
  if (!loaded) throw CommandError("demo: " + loaded.error());
  const auto figure = context.work_dir / "worlds.png";
  auto layout = render::render_scene_figure(figure, loaded->scenario, loaded->map, chosen);
  if (!layout) throw CommandError("demo: " + layout.error());
  auto history = render::read_run_history(context.run_dir);
  if (!history) throw CommandError("demo: " + history.error());
  const auto curves = context.work_dir / "curves.png";
  if (Status status = render::render_run_curves(curves, std::span(&*history, 1)); !status) {
    throw CommandError("demo: " + status.message());
  }
  return {fmt::format("{} worlds of {}scenario {} ({} scored actors; worlds' end points {:.1f} m "
                      "apart on average) -> {}",
                      chosen->num_worlds, labelled ? "interaction " : "", chosen->scenario_id,
                      chosen->num_actors(), eval::world_spread(*chosen), figure.string()),
          "training curves -> " + curves.string()};
}
#endif

// The demo's stages in order. Later pipeline stages are appended here.
std::vector<DemoStage> demo_stages() {
  return {
      {"synth", run_synth_stage},
      {"inspect", run_inspect_stage},
#ifdef JP_WITH_TORCH
      {"train", run_train_stage},
      {"evaluate", run_evaluate_stage},
#endif
#if defined(JP_WITH_TORCH) && defined(JP_WITH_RENDER)
      {"render", run_render_stage},
#endif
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
  if (options.threads.empty()) {
    // torch's OpenMP and OpenBLAS spin at their barriers and collapse on a busy machine: one
    // thread. Generation and preprocessing are whole-scenario jobs that do not spin: a worker
    // per core, as `preprocess` does by default.
    context.threads = 1;
    context.job_threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 256u));
  } else {
    context.threads = parse_number_option<int>("--threads", options.threads, 1, 256);
    context.job_threads = context.threads;
  }
  if (!options.epochs.empty()) {
    context.epochs = parse_number_option<int64_t>("--epochs", options.epochs, 1, 1000);
  }
  context.preset = options.preset;
  if (auto preset = synth::preset_config(options.preset, context.seed); !preset) {
    throw CommandError("demo: --preset: " + preset.error());
  }

  // One demo per working folder: a second one is refused before it writes anything.
  auto lock = DirLock::acquire(context.work_dir, "demo folder");
  if (!lock) throw CommandError("demo: " + lock.error());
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
#ifdef JP_WITH_TORCH
  for (const std::string& line : context.verdict) std::printf("%s\n", line.c_str());
#endif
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
  command.app->add_option("--preset", options->preset, "synth preset: interaction or default")
      ->capture_default_str();
  command.app->add_option("--threads", options->threads, "threads of every stage: generation, preprocessing, torch + OpenBLAS in training and "
                          "prediction (default: 1 for torch, one worker per core for generation and "
                          "preprocessing; see README, threads)");
  command.app->add_option("--epochs", options->epochs,
                          "training epochs (torch builds; default: configs/demo.yaml's)");
  command.run = [options] { return run_demo(*options); };
  return command;
}

}  // namespace jp::cli
