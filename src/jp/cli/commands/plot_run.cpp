// `jointpred plot-run RUN_DIR [RUN_DIR...] --out curves.(png|svg) [--size WxH]`: training and
// validation loss, learning rate and validation metrics per epoch of one or several training
// runs (their metrics.jsonl) on shared axes.
#include <charconv>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "jp/cli/command.h"
#include "jp/render/curve_plot.h"
#include "jp/render/run_history.h"

namespace jp::cli {

namespace {

struct PlotRunOptions {
  std::vector<std::string> run_dirs;
  std::string out;
  std::string size = "1500x900";
};

int run_plot_run(const PlotRunOptions& options) {
  if (options.run_dirs.empty()) throw CommandError("plot-run: give at least one RUN_DIR");
  if (options.out.empty()) throw CommandError("plot-run: --out curves.png|curves.svg is required");
  render::CurvePlotOptions plot;
  const size_t x = options.size.find('x');
  bool ok = x != std::string::npos;
  if (ok) {
    const char* text = options.size.data();
    const auto [w_end, w_ec] = std::from_chars(text, text + x, plot.width);
    const auto [h_end, h_ec] = std::from_chars(text + x + 1, text + options.size.size(), plot.height);
    ok = w_ec == std::errc() && h_ec == std::errc() && w_end == text + x &&
         h_end == text + options.size.size() && plot.width >= 300 && plot.height >= 200 &&
         plot.width <= render::Canvas::kMaxSide && plot.height <= render::Canvas::kMaxSide;
  }
  if (!ok) {
    throw CommandError("plot-run: --size '" + options.size +
                       "': expected WxH with at least 300x200 pixels, e.g. 1500x900");
  }
  std::vector<render::RunHistory> runs;
  for (const auto& dir : options.run_dirs) {
    auto history = render::read_run_history(dir);
    if (!history) throw CommandError(history.error());
    runs.push_back(std::move(*history));
  }
  const Status status = render::render_run_curves(options.out, runs, plot);
  if (!status) throw CommandError(status.message());
  std::printf("wrote %s (%zu run%s)\n", options.out.c_str(), runs.size(),
              runs.size() == 1 ? "" : "s");
  return 0;
}

}  // namespace

Command add_plot_run_command(CLI::App& root) {
  auto options = std::make_shared<PlotRunOptions>();
  Command command;
  command.app = root.add_subcommand(
      "plot-run", "Plot training curves (loss, validation metrics per epoch) of training runs");
  command.app->add_option("RUN_DIR", options->run_dirs, "training run folders (with metrics.jsonl)");
  command.app->add_option("--out", options->out, "output figure, .png or .svg");
  command.app->add_option("--size", options->size, "figure size in pixels, WxH")
      ->capture_default_str();
  command.run = [options] { return run_plot_run(*options); };
  return command;
}

}  // namespace jp::cli
