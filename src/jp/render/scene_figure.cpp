#include "jp/render/scene_figure.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>

#include "jp/core/check.h"
#include "jp/render/color.h"

namespace jp::render {

namespace {

struct FigureFrame {
  double ui = 1.0;
  double title_h = 0.0;
  double legend_h = 0.0;
  double pad = 0.0;
  double header_h = 0.0;
};

FigureFrame figure_frame(int width, int height, bool legend, bool headers) {
  FigureFrame f;
  f.ui = std::clamp(std::min(width, height) / 800.0, 0.6, 3.0);
  f.title_h = 30.0 * f.ui;
  f.legend_h = legend ? 32.0 * f.ui : 0.0;
  f.pad = 8.0 * f.ui;
  f.header_h = headers ? 22.0 * f.ui : 0.0;
  return f;
}

void set_font(cairo_t* cr, double size_px, bool bold = false) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size_px);
}

double text_width(cairo_t* cr, const std::string& text) {
  cairo_text_extents_t extents;
  cairo_text_extents(cr, text.c_str(), &extents);
  return extents.x_advance;
}

std::string format(const char* fmt, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), fmt, value);
  return buffer;
}

std::vector<int> chosen_worlds(const eval::Forecast* forecast, const WorldChoice& choice,
                               int best_world) {
  if (forecast == nullptr) return {-1};
  switch (choice.kind) {
    case WorldChoice::Kind::kAll: {
      std::vector<int> all(static_cast<size_t>(forecast->num_worlds));
      for (int k = 0; k < forecast->num_worlds; ++k) all[static_cast<size_t>(k)] = k;
      return all;
    }
    case WorldChoice::Kind::kBest:
      return {best_world};
    case WorldChoice::Kind::kIndex:
      return {choice.index};
  }
  return {-1};
}

// Legend: colour swatches and line samples in one row along the bottom of the figure.
void paint_legend(cairo_t* cr, double x, double y, double width, double height, double ui,
                  bool has_gt, bool has_prediction) {
  set_source(cr, rgb_hex(0xffffff));
  cairo_rectangle(cr, x, y, width, height);
  cairo_fill(cr);
  set_font(cr, 12.0 * ui);
  const double mid = y + 0.5 * height;
  double cursor = x + 10.0 * ui;
  const double gap = 18.0 * ui;
  const auto label = [&](const std::string& text) {
    set_source(cr, kText);
    cairo_move_to(cr, cursor, mid + 4.0 * ui);
    cairo_show_text(cr, text.c_str());
    cursor += text_width(cr, text) + gap;
  };
  const auto swatch = [&](Rgb color) {
    const double w = 16.0 * ui;
    const double h = 8.0 * ui;
    cairo_rectangle(cr, cursor, mid - 0.5 * h, w, h);
    set_source(cr, color);
    cairo_fill_preserve(cr);
    set_source(cr, mix(color, rgb_hex(0x000000), 0.5));
    cairo_set_line_width(cr, 1.0 * ui);
    cairo_stroke(cr);
    cursor += w + 5.0 * ui;
  };
  const double line_len = 30.0 * ui;
  const auto line_sample = [&](auto color_at, double line_width) {
    constexpr int kPieces = 8;
    cairo_set_line_width(cr, line_width);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    for (int i = 0; i < kPieces; ++i) {
      const double t = (i + 0.5) / kPieces;
      const auto [color, alpha] = color_at(t);
      set_source(cr, color, alpha);
      cairo_move_to(cr, cursor + line_len * i / kPieces, mid);
      cairo_line_to(cr, cursor + line_len * (i + 1) / kPieces, mid);
      cairo_stroke(cr);
    }
    cursor += line_len + 5.0 * ui;
  };
  swatch(kFocal);
  label("focal agent");
  swatch(agent_color(1));
  swatch(agent_color(2));
  label("scored agents");
  swatch(kOtherAgent);
  label("other agents");
  line_sample([](double t) { return std::pair<Rgb, double>{agent_color(1), 0.12 + 0.88 * t}; },
              2.6 * ui);
  label("observed history (5 s, fading with age)");
  if (has_gt) {
    line_sample([](double) { return std::pair<Rgb, double>{kGroundTruth, 0.85}; }, 1.4 * ui);
    label("ground truth (6 s)");
  }
  if (has_prediction) {
    line_sample([](double t) {
      return std::pair<Rgb, double>{prediction_color(agent_color(1), t), 0.95};
    }, 2.6 * ui);
    label("prediction, now \u2192 6 s");
  }
}

}  // namespace

Expected<WorldChoice> WorldChoice::parse(std::string_view text) {
  if (text == "all") return WorldChoice{Kind::kAll, 0};
  if (text == "best") return WorldChoice{Kind::kBest, 0};
  int number = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), number);
  if (ec != std::errc() || end != text.data() + text.size() || number < 1) {
    return Error{"--worlds '" + std::string(text) +
                 "': expected 'all', 'best' or a world number 1..K"};
  }
  return WorldChoice{Kind::kIndex, number - 1};
}

Status check_forecast_matches(const av2::Scenario& scenario, const eval::Forecast& forecast) {
  const std::string what = "forecast for scenario '" + forecast.scenario_id + "'";
  if (forecast.scenario_id != scenario.scenario_id) {
    return Error{what + ": does not match scenario '" + scenario.scenario_id + "'"};
  }
  for (const auto& id : forecast.track_ids) {
    if (scenario.find_track(id) == nullptr) {
      return Error{what + ": track '" + id + "' is not in the scenario"};
    }
  }
  return Status::ok();
}

eval::Forecast with_ground_truth(const av2::Scenario& scenario, const eval::Forecast& forecast) {
  eval::Forecast out = forecast;
  if (out.gt || !scenario.has_future()) return out;
  eval::GroundTruth gt;
  const size_t num_actors = static_cast<size_t>(out.num_actors());
  const size_t num_steps = static_cast<size_t>(out.num_steps);
  gt.positions_W.assign(num_actors * num_steps * 2, 0.0);
  gt.valid.assign(num_actors * num_steps, 0);
  bool any = false;
  for (size_t a = 0; a < num_actors; ++a) {
    const av2::Track* track = scenario.find_track(out.track_ids[a]);
    if (track == nullptr) continue;
    for (size_t t = 0; t < num_steps; ++t) {
      const av2::ObjectState* s = track->state_at(av2::kNumObservedSteps + static_cast<int>(t));
      if (s == nullptr) continue;
      gt.positions_W[(a * num_steps + t) * 2] = s->x_W;
      gt.positions_W[(a * num_steps + t) * 2 + 1] = s->y_W;
      gt.valid[a * num_steps + t] = 1;
      any = true;
    }
  }
  if (any) out.gt = std::move(gt);
  return out;
}

Expected<SceneFigureLayout> layout_scene_figure(const av2::Scenario& scenario,
                                                const eval::Forecast* forecast,
                                                const SceneFigureOptions& options) {
  if (options.width < 1 || options.height < 1 || options.width > Canvas::kMaxSide ||
      options.height > Canvas::kMaxSide) {
    return Error{"figure size " + std::to_string(options.width) + "x" +
                 std::to_string(options.height) + " outside 1.." +
                 std::to_string(Canvas::kMaxSide) + " pixels"};
  }
  SceneFigureLayout layout;
  if (forecast != nullptr) {
    JP_RETURN_IF_ERROR(eval::validate(*forecast, {.num_worlds = std::nullopt, .num_steps = forecast->num_steps}));
    JP_RETURN_IF_ERROR(check_forecast_matches(scenario, *forecast));
    const eval::Forecast scored = with_ground_truth(scenario, *forecast);
    if (scored.gt) {
      JP_ASSIGN_OR_RETURN(eval::ScenarioMetrics metrics, eval::evaluate_scenario(scored));
      layout.metrics = std::move(metrics);
    }
    if (layout.metrics && layout.metrics->multi) {
      layout.best_world = layout.metrics->multi->best_world;
    } else {
      layout.best_world = static_cast<int>(
          std::max_element(forecast->probs.begin(), forecast->probs.end()) -
          forecast->probs.begin());
    }
    if (options.worlds.kind == WorldChoice::Kind::kIndex &&
        options.worlds.index >= forecast->num_worlds) {
      return Error{"--worlds " + std::to_string(options.worlds.index + 1) +
                   ": the forecast has " + std::to_string(forecast->num_worlds) + " worlds"};
    }
  }
  const std::vector<int> worlds = chosen_worlds(forecast, options.worlds, layout.best_world);
  const WorldBox box = focus_box(scenario, forecast, worlds, options.focus);
  const FigureFrame f = figure_frame(options.width, options.height, options.legend,
                                     forecast != nullptr);

  // The grid whose panels show the focus box largest.
  const int count = static_cast<int>(worlds.size());
  const double grid_w = options.width;
  const double grid_h = std::max(1.0, options.height - f.title_h - f.legend_h);
  int best_cols = 1;
  double best_ppm = -1.0;
  for (int cols = 1; cols <= count; ++cols) {
    const int rows = (count + cols - 1) / cols;
    const double cell_w = (grid_w - f.pad * (cols + 1)) / cols;
    const double map_h = (grid_h - f.pad * (rows + 1)) / rows - f.header_h;
    const double ppm = std::min(cell_w / box.width(), map_h / box.height());
    if (ppm > best_ppm) {
      best_ppm = ppm;
      best_cols = cols;
    }
  }
  const int cols = best_cols;
  const int rows = (count + cols - 1) / cols;
  const double cell_w = std::max(1.0, (grid_w - f.pad * (cols + 1)) / cols);
  const double cell_h = std::max(1.0 + f.header_h, (grid_h - f.pad * (rows + 1)) / rows);
  for (int i = 0; i < count; ++i) {
    const int row = i / cols;
    const int col = i % cols;
    PanelLayout panel;
    panel.rect = {f.pad + col * (cell_w + f.pad),
                  f.title_h + f.pad + row * (cell_h + f.pad) + f.header_h, cell_w,
                  cell_h - f.header_h};
    panel.view = fit_view(box, panel.rect);
    panel.world_idx = worlds[static_cast<size_t>(i)];
    layout.panels.push_back(panel);
  }
  return layout;
}

Expected<SceneFigureLayout> draw_scene_figure(Canvas& canvas, const av2::Scenario& scenario,
                                              const av2::StaticMap& map,
                                              const eval::Forecast* forecast,
                                              const SceneFigureOptions& options) {
  SceneFigureOptions sized = options;
  sized.width = canvas.width();
  sized.height = canvas.height();
  JP_ASSIGN_OR_RETURN(SceneFigureLayout layout, layout_scene_figure(scenario, forecast, sized));
  const FigureFrame f = figure_frame(sized.width, sized.height, sized.legend, forecast != nullptr);
  cairo_t* cr = canvas.cr();
  set_source(cr, rgb_hex(0xffffff));
  cairo_paint(cr);

  // Title line.
  std::string title = "scenario " + scenario.scenario_id;
  if (!scenario.city.empty()) title += "  \u00b7  " + scenario.city;
  std::string subtitle = std::to_string(scenario.tracks.size()) + " tracks, " +
                         std::to_string(scenario.scored_tracks().size()) + " scored";
  if (forecast != nullptr) {
    subtitle += "  \u00b7  " + std::to_string(forecast->num_worlds) + " predicted worlds of " +
                std::to_string(forecast->num_actors()) + " agents";
    if (layout.metrics && layout.metrics->multi) {
      subtitle += "  \u00b7  minSFDE " + format("%.2f m", layout.metrics->multi->min_sfde) +
                  ", minSADE " + format("%.2f m", layout.metrics->multi->min_sade);
    }
  }
  set_font(cr, 14.0 * f.ui, true);
  set_source(cr, kText);
  cairo_move_to(cr, f.pad, 0.5 * f.title_h + 5.0 * f.ui);
  cairo_show_text(cr, title.c_str());
  const double after_title = f.pad + text_width(cr, title) + 16.0 * f.ui;
  set_font(cr, 12.0 * f.ui);
  set_source(cr, rgb_hex(0x57606a));
  cairo_move_to(cr, after_title, 0.5 * f.title_h + 5.0 * f.ui);
  cairo_show_text(cr, subtitle.c_str());

  const AgentPalette palette(scenario, forecast);
  SceneStyle style;
  style.centerlines = sized.centerlines;
  style.ui_scale = f.ui;
  for (const PanelLayout& panel : layout.panels) {
    ScenePanel content{&scenario, &map, forecast, panel.world_idx};
    paint_scene_panel(cr, panel.rect, panel.view, content, palette, style);
    const bool best = forecast != nullptr && panel.world_idx == layout.best_world;
    cairo_rectangle(cr, panel.rect.x, panel.rect.y, panel.rect.width, panel.rect.height);
    set_source(cr, best ? kBestWorld : rgb_hex(0x8c959f));
    cairo_set_line_width(cr, (best ? 3.0 : 1.0) * f.ui);
    cairo_stroke(cr);
    if (forecast == nullptr) continue;

    // Panel header: world number, probability and its scene-level errors, shrunk (then
    // abbreviated) to fit narrow panels.
    const int k = panel.world_idx;
    const double prob = forecast->probs[static_cast<size_t>(k)];
    const bool has_errors = layout.metrics && layout.metrics->multi;
    const double sfde = has_errors ? layout.metrics->multi->world_fde[static_cast<size_t>(k)] : 0.0;
    const double sade = has_errors ? layout.metrics->multi->world_ade[static_cast<size_t>(k)] : 0.0;
    std::string header = "world " + std::to_string(k + 1) + "  \u00b7  p = " + format("%.2f", prob);
    std::string compact = format("#%.0f", k + 1.0) + " p " + format("%.2f", prob);
    if (has_errors) {
      header += "  \u00b7  SFDE " + format("%.2f m", sfde) + "  \u00b7  SADE " + format("%.2f m", sade);
      compact += " SFDE " + format("%.2f", sfde) + " SADE " + format("%.2f", sade);
    }
    const std::string mark = best ? "\u2605 best" : "";
    const double base_size = 12.5 * f.ui;
    set_font(cr, base_size, true);
    const double mark_w = best ? text_width(cr, mark) + 8.0 * f.ui : 0.0;
    const double room = std::max(1.0, panel.rect.width - mark_w - 4.0 * f.ui);
    set_font(cr, base_size, best);
    double size = base_size;
    if (const double w = text_width(cr, header); w > room) {
      size = base_size * room / w;
      if (size < 9.0 * f.ui) {
        header = compact;
        set_font(cr, base_size, best);
        size = std::min(base_size, base_size * room / text_width(cr, header));
      }
    }
    const double baseline = panel.rect.y - 6.0 * f.ui;
    set_font(cr, size, best);
    set_source(cr, kText);
    cairo_move_to(cr, panel.rect.x + 2.0 * f.ui, baseline);
    cairo_show_text(cr, header.c_str());
    if (best) {
      set_font(cr, std::max(size, 9.0 * f.ui), true);
      set_source(cr, kBestWorld);
      cairo_move_to(cr, panel.rect.x + panel.rect.width - text_width(cr, mark) - 2.0 * f.ui,
                    baseline);
      cairo_show_text(cr, mark.c_str());
    }
  }
  if (sized.legend) {
    paint_legend(cr, 0.0, sized.height - f.legend_h, sized.width, f.legend_h, f.ui,
                 scenario.has_future(), forecast != nullptr);
  }
  return layout;
}

Expected<SceneFigureLayout> render_scene_figure(const std::filesystem::path& path,
                                                const av2::Scenario& scenario,
                                                const av2::StaticMap& map,
                                                const eval::Forecast* forecast,
                                                const SceneFigureOptions& options) {
  JP_ASSIGN_OR_RETURN(Canvas canvas, Canvas::for_file(path, options.width, options.height));
  JP_ASSIGN_OR_RETURN(SceneFigureLayout layout,
                      draw_scene_figure(canvas, scenario, map, forecast, options));
  JP_RETURN_IF_ERROR(canvas.finish());
  return layout;
}

}  // namespace jp::render
