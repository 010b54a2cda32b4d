// `jointpred experiment --models m1,m2,... --data DIR --out DIR [--configs DIR] [--overlay FILE]
// [--set key=value ...] [--warm-start MODEL] [--second-seed MODEL]`: trains (or loads) each model, evaluates it on the validation split and
// times it, and writes the paper's Tables I and II (experiment/experiment.h); in render builds
// also <out>/figures/: each model's worlds on the same interaction scene and the training curves.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "jp/cli/command.h"
#include "jp/core/interrupt.h"
#include "jp/experiment/experiment.h"
#ifdef JP_WITH_RENDER
#include "jp/av2/dataset.h"
#include "jp/render/curve_plot.h"
#include "jp/render/run_history.h"
#include "jp/render/scene_figure.h"
#endif

namespace jp::cli {

namespace {

struct ExperimentCliOptions {
  std::string models;
  std::string data;
  std::string out;
  std::string configs;  // empty: the paper configurations embedded in the binary
  std::string overlay;
  std::vector<std::string> set;
  int threads = 1;
  std::string device = "cpu";
  int num_worlds = 6;
  int sample_repeats = 3;
  int64_t timing_scenes = 0;
  int timing_repeats = 3;
  std::string warm_start;
  std::string second_seed;
  std::string submissions;
};

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

#ifdef JP_WITH_RENDER
// <out>/figures/worlds_<run>.png for every model on the figure scene, and training_curves.png.
void write_figures(const experiment::ExperimentResult& result, const std::filesystem::path& data,
                   const std::filesystem::path& out) {
  namespace fs = std::filesystem;
  const fs::path dir = out / "figures";
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw CommandError(dir.string() + ": cannot create (" + ec.message() + ")");
  if (!result.figure_scenario_id.empty()) {
    auto index = av2::discover_dataset(data / "val" / result.figure_scenario_id);
    if (!index) throw run_error(index.error());
    auto loaded = av2::load_scenario(index->scenarios.front());
    if (!loaded) throw run_error(loaded.error());
    for (const auto& figure : result.figures) {
      const fs::path path = dir / ("worlds_" + figure.model + ".png");
      auto layout = render::render_scene_figure(path, loaded->scenario, loaded->map, &figure.forecast);
      if (!layout) throw run_error(layout.error());
      std::printf("%s: %d worlds of scenario %s -> %s\n", figure.row.c_str(),
                  figure.forecast.num_worlds, result.figure_scenario_id.c_str(), path.c_str());
    }
  }
  std::vector<render::RunHistory> histories;
  for (const auto& run : result.runs) {
    auto history = render::read_run_history(run.run_dir);
    if (!history) throw run_error(history.error());
    histories.push_back(std::move(*history));
  }
  if (!histories.empty()) {
    const fs::path path = dir / "training_curves.png";
    if (Status status = render::render_run_curves(path, histories); !status) {
      throw run_error(status.message());
    }
    std::printf("training curves of %zu runs -> %s\n", histories.size(), path.c_str());
  }
}
#endif

int run_experiment_command(const ExperimentCliOptions& cli) {
  experiment::ExperimentOptions options;
  options.models = split_list(cli.models);
  if (cli.models == "all") {
    options.models.clear();
    for (const auto& m : experiment::kPaperModels) options.models.push_back(m.name);
  }
  if (options.models.empty()) throw CommandError("--models: no model names");
  options.data = cli.data;
  options.out = cli.out;
  options.config_dir = cli.configs;
  options.overlay = cli.overlay;
  options.overrides = cli.set;
  options.threads = cli.threads;
  options.device = cli.device;
  options.num_worlds = cli.num_worlds;
  options.sample_repeats = cli.sample_repeats;
  options.max_timing_scenes = cli.timing_scenes;
  options.timing_repeats = cli.timing_repeats;
  options.warm_start_from = cli.warm_start;
  options.second_seed_model = cli.second_seed;
  options.submissions = cli.submissions;
  install_interrupt_handler();  // Ctrl-C stops the current training between steps
  auto result = experiment::run_experiment(options);
  if (!result) throw run_error(result.error());
  std::printf("%s", experiment::tables_markdown(*result, options.num_worlds).c_str());
  std::printf("\ntables -> %s, %s\n", result->markdown.c_str(), result->json.c_str());
  for (const auto& s : result->submissions) {
    std::printf("test submission of %s%s: %ld scenarios, %ld rows -> %s\n", s.model.c_str(),
                s.variant.empty() ? ""
                                  : (" (" + s.variant + ", seed " + std::to_string(s.seed) + ")").c_str(),
                static_cast<long>(s.scenarios), static_cast<long>(s.rows), s.file.c_str());
  }
#ifdef JP_WITH_RENDER
  write_figures(*result, options.data, options.out);
#endif
  return 0;
}

}  // namespace

Command add_experiment_command(CLI::App& root) {
  auto o = std::make_shared<ExperimentCliOptions>();
  CLI::App* app = root.add_subcommand(
      "experiment", "train/load, evaluate and time several models; write Tables I and II");
  app->add_option("--models", o->models,
                  "comma-separated configuration names, or all (the six paper models)")
      ->required();
  app->add_option("--data", o->data, "AV2 tree with train/ and val/ splits")->required();
  app->add_option("--out", o->out, "results folder (runs/, cache/, tables.md, results.json)")
      ->required();
  app->add_option("--configs", o->configs, "folder of <model>.yaml configurations, on disk or embedded (e.g. study: configs/study/); default: configs/paper/, embedded in the binary");
  app->add_option("--overlay", o->overlay, "YAML applied on top of every model's configuration");
  app->add_option("--set", o->set, "override a configuration key: key=value (repeatable)");
  app->add_option("--threads", o->threads, "torch + OpenBLAS threads (default 1; 0: all cores)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--device", o->device,
                  "cpu, cuda or cuda:N: training, evaluation and the Table II timing");
  app->add_option("--submissions", o->submissions,
                  "also write every model's multi-world AV2 submission for the test split into "
                  "this folder (generative models: variants a and b, one per sampling seed)");
  app->add_option("--num-worlds", o->num_worlds, "K")->check(CLI::Range(1, 64));
  app->add_option("--sample-repeats", o->sample_repeats,
                  "generative models: evaluations with sampling seeds 0..n-1")
      ->check(CLI::Range(1, 100));
  app->add_option("--timing-scenes", o->timing_scenes, "validation scenes timed (0: all)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--warm-start", o->warm_start,
                  "MODEL: the models listed after it start from its last.ckpt (the tensors whose "
                  "name and shape match; fresh optimizer and schedule)");
  app->add_option("--second-seed", o->second_seed,
                  "MODEL: train it again with run.seed + 1 (runs/MODEL_seed2) and add its row");
  app->add_option("--timing-repeats", o->timing_repeats, "timed runs per scene (median)")
      ->check(CLI::Range(1, 100));
  return {app, [o] { return run_experiment_command(*o); }};
}

}  // namespace jp::cli
