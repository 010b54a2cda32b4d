// `jointpred demo [--out DIR] [--scenarios N] [--seed S] [--threads N]`: the README's main
// command. Runs the pipeline end to end on a small synthetic data set, in process:
//   1. synth    generate N AV2-format scenarios into DIR/data (train / val / test)
//   2. inspect  load every scenario back through the AV2 reader and total what is there
//   3. train    (torch builds) a small SIMPL (configs/simpl_small.yaml values) on train/, DIR/run
//   4. evaluate (torch builds) predict val/ and score it: marginal recombination vs naive worlds
//   5. render   (torch + render builds) the predicted worlds of one val scene and the training
//               curves as PNG figures
// and prints a short report. Each stage is one function over the shared DemoContext; later
// stages (preprocess, train, evaluate, render) append themselves to demo_stages().
#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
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
#include "jp/train/trainer.h"
#endif
#if defined(JP_WITH_TORCH) && defined(JP_WITH_RENDER)
#include "jp/render/curve_plot.h"
#include "jp/render/run_history.h"
#include "jp/render/scene_figure.h"
#endif

namespace jp::cli {

namespace {

struct DemoOptions {
  std::string out = "demo-out";  // working folder; the data set goes to <out>/data
  std::string scenarios = "40";  // synthetic scenarios over train / val / test
  std::string seed = "1";
  std::string threads = "1";
  std::string epochs = "4";      // training epochs (torch builds)
};

// What the stages share: options in, each stage's results out for the ones after it.
struct DemoContext {
  std::filesystem::path work_dir;
  std::filesystem::path data_dir;  // <work_dir>/data, the AV2 tree
  int64_t num_scenarios = 40;
  uint64_t seed = 1;
  int threads = 1;
  synth::DatasetSummary synth_summary;  // filled by the synth stage
  int64_t epochs = 4;                   // training epochs (torch builds)
  std::filesystem::path run_dir;        // <work_dir>/run, filled by the train stage
#ifdef JP_WITH_TORCH
  std::vector<eval::Forecast> recombined;  // val forecasts (recombination), evaluate stage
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

#ifdef JP_WITH_TORCH
// The small CPU configuration of configs/simpl_small.yaml, embedded so that the demo runs from
// any folder.
train::TrainConfig demo_train_config(const DemoContext& context) {
  auto config = train::load_train_config(
      "", {"model.d_embed=32", "model.n_scene_layer=2", "model.n_scene_head=4",
           "optim.lr=2e-3", "optim.decay_epoch=" + std::to_string(std::max<int64_t>(1, context.epochs - 1)),
           "optim.lr_decayed=5e-4", "run.batch_size=4", "run.seed=" + std::to_string(context.seed),
           "run.epochs=" + std::to_string(context.epochs),
           "run.threads=" + std::to_string(context.threads)});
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
  cache_options.threads = context.threads;
  train::Trainer::Data data;
  for (const char* split : {"train", "val"}) {
    auto index = av2::discover_dataset(data_root / split);
    if (!index) throw CommandError("demo: " + index.error());
    const auto cache = context.run_dir / "cache" / split;
    auto built = data::build_scene_cache(*index, cache, cache_options);
    if (!built) throw CommandError("demo: " + built.error());
    (std::string(split) == "train" ? data.train_cache : data.val_cache) = cache;
  }
  auto trainer = train::Trainer::create(demo_train_config(context), data, context.run_dir, false);
  if (!trainer) throw CommandError("demo: " + trainer.error());
  auto summary = (*trainer)->run();
  if (!summary) throw CommandError("demo: " + summary.error());
  const auto& first = summary->history.front();
  const auto& last = summary->history.back();
  return {
      fmt::format("SIMPL D=32, 2 SFT layers, K=6, {} epochs on {} scenes -> {}", context.epochs,
                  last.train_scenes, context.run_dir.string()),
      fmt::format("train loss {:.3f} -> {:.3f}; val brier-minFDE6 {:.3f} -> {:.3f}",
                  first.train_loss, last.train_loss, first.val.brier_fde_k, last.val.brier_fde_k),
  };
}

std::vector<std::string> run_evaluate_stage(DemoContext& context) {
  std::vector<std::string> lines;
  for (const auto assembly : {joint::WorldAssembly::kRecombine, joint::WorldAssembly::kNaive}) {
    predict::PredictOptions options;
    options.checkpoint = context.run_dir / train::kBestCheckpointName;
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
    if (assembly == joint::WorldAssembly::kRecombine) context.recombined = predicted->forecasts;
    auto metrics = eval::evaluate_forecasts(predicted->forecasts);
    if (!metrics) throw CommandError("demo: " + metrics.error());
    const auto& m = metrics->aggregate;
    lines.push_back(fmt::format(
        "{:<9} worlds: minSADE {:.3f}  minSFDE {:.3f}  actorMR {:.3f}  actorCR {:.3f} | focal "
        "minFDE {:.3f} MR {:.3f}  ({} scenarios -> {})",
        joint::to_string(assembly), m.min_sade, m.min_sfde, m.actor_mr, m.actor_cr, m.min_fde,
        m.miss_rate, m.num_scenarios, file.string()));
  }
  // The constant-velocity baseline on the same scenes, for scale.
  auto index = av2::discover_dataset(context.data_dir / "val");
  if (!index) throw CommandError("demo: " + index.error());
  std::vector<eval::Forecast> cv;
  for (const auto& files : index->scenarios) {
    auto scenario = av2::Scenario::load(files.scenario_path);
    if (scenario && scenario->has_future()) cv.push_back(predict::constant_velocity_forecast(*scenario));
  }
  if (auto metrics = eval::evaluate_forecasts(cv); metrics) {
    const auto& m = metrics->aggregate;
    lines.push_back(fmt::format(
        "{:<9} (1 world): minSADE {:.3f}  minSFDE {:.3f}  actorMR {:.3f}  actorCR {:.3f} | focal "
        "minFDE {:.3f} MR {:.3f}  (a short CPU demo run; train longer for real numbers)",
        "const-vel", m.min_sade, m.min_sfde, m.actor_mr, m.actor_cr, m.min_fde, m.miss_rate));
  }
  return lines;
}
#endif

#if defined(JP_WITH_TORCH) && defined(JP_WITH_RENDER)
std::vector<std::string> run_render_stage(DemoContext& context) {
  if (context.recombined.empty()) throw CommandError("demo: no forecasts to draw");
  // The val scene with the most scored actors: the most to look at.
  const eval::Forecast* chosen = &context.recombined.front();
  for (const auto& f : context.recombined) {
    if (f.num_actors() > chosen->num_actors()) chosen = &f;
  }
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
  return {fmt::format("{} worlds of scenario {} ({} scored actors) -> {}", chosen->num_worlds,
                      chosen->scenario_id, chosen->num_actors(), figure.string()),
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
  context.threads = parse_number_option<int>("--threads", options.threads, 1, 256);
  context.epochs = parse_number_option<int64_t>("--epochs", options.epochs, 1, 1000);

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
  command.app->add_option("--threads", options->threads, "threads of every stage: generation, preprocessing, torch + OpenBLAS in training and "
                          "prediction (default 1; see README, threads)")
      ->capture_default_str();
  command.app->add_option("--epochs", options->epochs, "training epochs (torch builds)")
      ->capture_default_str();
  command.run = [options] { return run_demo(*options); };
  return command;
}

}  // namespace jp::cli
