// A scene figure: a title line, one or more scene panels (paper Fig. 2: with `all` worlds, a
// grid with one panel per predicted world titled with its probability, SFDE and SADE, the best
// world framed) and a legend. The library entry point for other tools (jointpred render, demo).
#pragma once

#include <filesystem>
#include <optional>
#include <string_view>
#include <vector>

#include "jp/av2/scenario.h"
#include "jp/av2/static_map.h"
#include "jp/core/status.h"
#include "jp/eval/forecast.h"
#include "jp/eval/metrics.h"
#include "jp/render/canvas.h"
#include "jp/render/scene_painter.h"
#include "jp/render/view_transform.h"

namespace jp::render {

// Which predicted worlds to draw.
struct WorldChoice {
  enum class Kind { kAll, kBest, kIndex };
  Kind kind = Kind::kAll;
  int index = 0;  // 0-based world, for kIndex

  // "all", "best" or a 1-based world number N (as the panel titles count); else an error.
  static Expected<WorldChoice> parse(std::string_view text);
};

struct SceneFigureOptions {
  int width = 1600;   // px
  int height = 1000;  // px
  WorldChoice worlds;
  FocusOptions focus;
  bool centerlines = true;
  bool legend = true;
};

struct PanelLayout {
  PixelRect rect;      // the map area of the panel, px
  ViewTransform view;  // world-to-image transform of that area
  int world_idx = -1;  // world drawn (0-based), -1 when no prediction is drawn
};

struct SceneFigureLayout {
  std::vector<PanelLayout> panels;
  int best_world = -1;                        // 0-based, -1 without a forecast
  std::optional<eval::ScenarioMetrics> metrics;  // when ground truth was available
};

// Checks that a forecast can be drawn on this scenario: every track id names a track of the
// scenario (else "forecast for scenario X: track 'Y' is not in the scenario"), and the scenario
// ids agree.
Status check_forecast_matches(const av2::Scenario& scenario, const eval::Forecast& forecast);

// The forecast with ground truth filled from the scenario's future states when it carries none
// and the scenario has them (so a test-style prediction file still gets SFDE/SADE on val data).
eval::Forecast with_ground_truth(const av2::Scenario& scenario, const eval::Forecast& forecast);

// Plans the figure (panels and their transforms) without drawing.
Expected<SceneFigureLayout> layout_scene_figure(const av2::Scenario& scenario,
                                                const eval::Forecast* forecast,
                                                const SceneFigureOptions& options);

// Draws the figure onto `canvas` (its size replaces options.width/height) and returns the layout.
Expected<SceneFigureLayout> draw_scene_figure(Canvas& canvas, const av2::Scenario& scenario,
                                              const av2::StaticMap& map,
                                              const eval::Forecast* forecast,
                                              const SceneFigureOptions& options = {});

// Draws to `path` (.png or .svg). Errors name the file and the cause.
Expected<SceneFigureLayout> render_scene_figure(const std::filesystem::path& path,
                                                const av2::Scenario& scenario,
                                                const av2::StaticMap& map,
                                                const eval::Forecast* forecast,
                                                const SceneFigureOptions& options = {});

}  // namespace jp::render
