// `jointpred render --data SCENARIO_DIR [--predictions FILE] --out FIG.(png|svg)
//  [--worlds all|best|N] [--size WxH] [--scenario ID]`: draws one scenario (map, tracks, ground
// truth) and, with a forecast file (issue 5 format), its predicted worlds: one panel per world
// with probability, SFDE and SADE (paper Fig. 2), the best world framed.
#include <charconv>
#include <cstdio>
#include <memory>
#include <string>

#include "jp/av2/dataset.h"
#include "jp/cli/command.h"
#include "jp/core/file_util.h"
#include "jp/core/log.h"
#include "jp/eval/forecast_json.h"
#include "jp/render/scene_figure.h"

namespace jp::cli {

namespace {

struct RenderOptions {
  std::string data;         // a scenario folder, parquet, or data set (then --scenario)
  std::string scenario_id;  // picks one scenario of a data set
  std::string predictions;  // forecast JSON (not empty); may hold other scenarios
  std::string out;
  std::string worlds = "all";
  std::string size = "1600x1000";
};

std::pair<int, int> parse_size(const std::string& text) {
  const size_t x = text.find('x');
  int width = 0;
  int height = 0;
  bool ok = x != std::string::npos;
  if (ok) {
    const auto [w_end, w_ec] = std::from_chars(text.data(), text.data() + x, width);
    const auto [h_end, h_ec] =
        std::from_chars(text.data() + x + 1, text.data() + text.size(), height);
    ok = w_ec == std::errc() && h_ec == std::errc() && w_end == text.data() + x &&
         h_end == text.data() + text.size();
  }
  if (!ok || width < 64 || height < 64 || width > render::Canvas::kMaxSide ||
      height > render::Canvas::kMaxSide) {
    throw CommandError("render: --size '" + text + "': expected WxH with sides in 64.." +
                       std::to_string(render::Canvas::kMaxSide) + " pixels, e.g. 1600x1000");
  }
  return {width, height};
}

av2::ScenarioFiles pick_scenario(const RenderOptions& options) {
  auto index = av2::discover_dataset(options.data);
  if (!index) throw CommandError(index.error());
  if (!options.scenario_id.empty()) {
    for (const auto& files : index->scenarios) {
      if (files.scenario_id == options.scenario_id) return files;
    }
    throw CommandError("render: " + options.data + ": no scenario '" + options.scenario_id + "'");
  }
  if (index->scenarios.size() != 1) {
    throw CommandError("render: " + options.data + " holds " +
                       std::to_string(index->scenarios.size()) +
                       " scenarios; pass one scenario folder or --scenario ID");
  }
  return index->scenarios.front();
}

int run_render(const RenderOptions& options) {
  if (options.data.empty()) throw CommandError("render: --data SCENARIO_DIR is required");
  if (options.out.empty()) throw CommandError("render: --out FIG.png|FIG.svg is required");
  render::SceneFigureOptions figure;
  std::tie(figure.width, figure.height) = parse_size(options.size);
  auto worlds = render::WorldChoice::parse(options.worlds);
  if (!worlds) throw CommandError("render: " + worlds.error());
  figure.worlds = *worlds;
  if (auto format = render::format_for_path(options.out); !format) {
    throw CommandError("render: " + format.error());
  }

  auto loaded = av2::load_scenario(pick_scenario(options));
  if (!loaded) throw CommandError(loaded.error());

  std::optional<eval::Forecast> forecast;
  if (!options.predictions.empty()) {
    auto text = read_file_text(options.predictions);
    if (!text) throw CommandError(text.error());
    if (text->find_first_not_of(" \t\r\n") == std::string::npos) {
      throw CommandError(options.predictions + ": empty file (expected the forecast JSON that "
                         "`jointpred predict --out` writes)");
    }
    auto forecasts = eval::parse_forecasts_json(*text, options.predictions);
    if (!forecasts) throw CommandError(forecasts.error());
    for (auto& f : *forecasts) {
      if (f.scenario_id == loaded->scenario.scenario_id) forecast = std::move(f);
    }
    if (!forecast) {
      log::warn("render: {} has no forecast for scenario {}; drawing the scene only",
                options.predictions, loaded->scenario.scenario_id);
    }
  }
  const auto layout = render::render_scene_figure(options.out, loaded->scenario, loaded->map,
                                                  forecast ? &*forecast : nullptr, figure);
  if (!layout) throw CommandError(layout.error());
  std::printf("wrote %s (%dx%d, %zu panel%s)\n", options.out.c_str(), figure.width, figure.height,
              layout->panels.size(), layout->panels.size() == 1 ? "" : "s");
  return 0;
}

}  // namespace

Command add_render_command(CLI::App& root) {
  auto options = std::make_shared<RenderOptions>();
  Command command;
  command.app = root.add_subcommand(
      "render", "Draw a scenario and its predicted worlds as a PNG or SVG figure");
  command.app->add_option("--data", options->data,
                          "scenario folder (or scenario parquet, or a data set with --scenario)");
  command.app->add_option("--scenario", options->scenario_id,
                          "scenario id to draw when --data holds several");
  command.app->add_option("--predictions", options->predictions,
                          "forecast JSON (jointpred predict); the entry of this scenario is drawn");
  command.app->add_option("--out", options->out, "output figure, .png or .svg");
  command.app
      ->add_option("--worlds", options->worlds,
                   "all (one panel per world), best, or a world number N (1..K)")
      ->capture_default_str();
  command.app->add_option("--size", options->size, "figure size in pixels, WxH")
      ->capture_default_str();
  command.run = [options] { return run_render(*options); };
  return command;
}

}  // namespace jp::cli
