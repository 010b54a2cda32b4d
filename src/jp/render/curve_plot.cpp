#include "jp/render/curve_plot.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "jp/core/check.h"
#include "jp/render/color.h"
#include "jp/render/view_transform.h"

namespace jp::render {

namespace {

// A quantity of an epoch, or nullopt when the epoch lacks it (not validated).
using Getter = std::function<std::optional<double>(const EpochRecord&)>;

struct Series {
  Getter get;
  bool dashed = false;
};

struct PanelSpec {
  std::string title;
  std::string style_note;  // what solid and dashed mean
  std::vector<Series> series;
  bool mark_best = false;  // a dot at each run's best epoch on the first series
};

using Metrics = eval::ValidationMetrics;

// A validation number of the record (`val_loss`) or of its metrics (`val.minade_k`).
Getter val(double EpochRecord::*member) {
  return [member](const EpochRecord& r) -> std::optional<double> {
    if (!r.validated) return std::nullopt;
    return r.*member;
  };
}

Getter val(double Metrics::*member) {
  return [member](const EpochRecord& r) -> std::optional<double> {
    if (!r.validated) return std::nullopt;
    return r.val.*member;
  };
}

// The x axis counts epochs from 1, like the files and the logs (evaluation.md).
double epoch_axis(const EpochRecord& r) { return static_cast<double>(r.epoch + 1); }

std::vector<PanelSpec> panel_specs() {
  std::vector<PanelSpec> specs;
  specs.push_back({"loss", "solid: train, dashed: validation",
                   {{[](const EpochRecord& r) -> std::optional<double> { return r.train_loss; },
                     false},
                    {val(&EpochRecord::val_loss), true}},
                   false});
  specs.push_back({"learning rate", "",
                   {{[](const EpochRecord& r) -> std::optional<double> { return r.lr; }, false}},
                   false});
  specs.push_back({"val minADE (m)", "solid: K modes, dashed: 1 mode",
                   {{val(&Metrics::minade_k), false},
                    {val(&Metrics::minade_1), true}},
                   true});
  specs.push_back({"val minFDE (m)", "solid: K modes, dashed: 1 mode",
                   {{val(&Metrics::minfde_k), false},
                    {val(&Metrics::minfde_1), true}},
                   true});
  specs.push_back({"val miss rate", "solid: K modes, dashed: 1 mode",
                   {{val(&Metrics::mr_k), false}, {val(&Metrics::mr_1), true}},
                   true});
  specs.push_back({"val brier-minFDE (m)", "solid: K modes, dashed: 1 mode",
                   {{val(&Metrics::brier_fde_k), false},
                    {val(&Metrics::brier_fde_1), true}},
                   true});
  return specs;
}

Rgb run_color(size_t run_idx) {
  static constexpr std::array<Rgb, 8> kColors = {
      rgb_hex(0x1c64d6), rgb_hex(0xe8590c), rgb_hex(0x0b9c76), rgb_hex(0x9c36b5),
      rgb_hex(0xc2255c), rgb_hex(0x5c940d), rgb_hex(0x2fa8e0), rgb_hex(0x495057)};
  return kColors[run_idx % kColors.size()];
}

void set_font(cairo_t* cr, double size_px, bool bold = false) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size_px);
}

cairo_text_extents_t extents_of(cairo_t* cr, const std::string& text) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  return e;
}

// Round tick spacing (1, 2 or 5 times a power of ten) giving about `target` intervals.
double tick_step(double range, int target) {
  if (!(range > 0.0)) return 1.0;
  const double raw = range / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double normalized = raw / magnitude;
  const double nice = normalized < 1.5 ? 1.0 : (normalized < 3.5 ? 2.0 : (normalized < 7.5 ? 5.0 : 10.0));
  return nice * magnitude;
}

// Axis labels: fixed decimals from the tick step, or scientific notation for the whole axis when
// its values are tiny or huge (learning rates), so one axis never mixes the two.
bool axis_needs_scientific(double lo, double hi) {
  const double magnitude = std::max(std::abs(lo), std::abs(hi));
  return magnitude != 0.0 && (magnitude < 1e-2 || magnitude >= 1e5);
}

std::string tick_label(double value, double step, bool scientific) {
  char buffer[32];
  if (std::abs(value) < step * 1e-6) value = 0.0;
  if (scientific) {
    std::snprintf(buffer, sizeof(buffer), "%.1e", value);
  } else {
    const int decimals = std::clamp(static_cast<int>(std::ceil(-std::log10(step) - 1e-9)), 0, 6);
    std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  }
  return buffer;
}

void draw_panel(cairo_t* cr, const PixelRect& cell, const PanelSpec& spec,
                std::span<const RunHistory> runs, double ui) {
  // Data range over every run and series.
  double x_min = std::numeric_limits<double>::infinity();
  double x_max = -x_min;
  double y_min = x_min;
  double y_max = -x_min;
  for (const auto& run : runs) {
    for (const auto& record : run.epochs) {
      for (const auto& series : spec.series) {
        const auto value = series.get(record);
        if (!value || !std::isfinite(*value)) continue;
        y_min = std::min(y_min, *value);
        y_max = std::max(y_max, *value);
      }
    }
  }

  set_font(cr, 13.0 * ui, true);
  set_source(cr, kText);
  cairo_move_to(cr, cell.x, cell.y + 14.0 * ui);
  cairo_show_text(cr, spec.title.c_str());
  if (!spec.style_note.empty()) {
    const double title_w = extents_of(cr, spec.title).x_advance;
    set_font(cr, 11.0 * ui);
    set_source(cr, rgb_hex(0x57606a));
    cairo_move_to(cr, cell.x + title_w + 10.0 * ui, cell.y + 14.0 * ui);
    cairo_show_text(cr, spec.style_note.c_str());
  }

  const double left = 58.0 * ui;
  const double bottom = 34.0 * ui;
  const double top = 24.0 * ui;
  const PixelRect plot{cell.x + left, cell.y + top, cell.width - left - 8.0 * ui,
                       cell.height - top - bottom};
  set_source(cr, rgb_hex(0xfafbfc));
  cairo_rectangle(cr, plot.x, plot.y, plot.width, plot.height);
  cairo_fill(cr);

  if (!(y_min <= y_max)) {
    set_font(cr, 12.0 * ui);
    set_source(cr, rgb_hex(0x8c959f));
    const std::string note = "no validated epochs";
    const auto e = extents_of(cr, note);
    cairo_move_to(cr, plot.x + 0.5 * (plot.width - e.x_advance), plot.y + 0.5 * plot.height);
    cairo_show_text(cr, note.c_str());
    set_source(cr, rgb_hex(0x8c959f));
    cairo_set_line_width(cr, 1.0);
    cairo_rectangle(cr, plot.x, plot.y, plot.width, plot.height);
    cairo_stroke(cr);
    return;
  }
  // Every panel shares the epoch axis of all runs; a little room keeps end markers whole.
  for (const auto& run : runs) {
    for (const auto& record : run.epochs) {
      x_min = std::min(x_min, epoch_axis(record));
      x_max = std::max(x_max, epoch_axis(record));
    }
  }
  if (x_max - x_min < 1.0) {
    x_min -= 0.5;
    x_max += 0.5;
  }
  const double x_pad = 0.02 * (x_max - x_min);
  x_min -= x_pad;
  x_max += x_pad;
  if (y_max - y_min < 1e-12 * std::max(1.0, std::abs(y_max))) {
    const double d = y_max == 0.0 ? 1.0 : 0.1 * std::abs(y_max);
    y_min -= d;
    y_max += d;
  }
  const double y_pad = 0.06 * (y_max - y_min);
  y_min -= y_pad;
  y_max += y_pad;
  const auto to_u = [&](double x) { return plot.x + (x - x_min) / (x_max - x_min) * plot.width; };
  const auto to_v = [&](double y) {
    return plot.y + plot.height - (y - y_min) / (y_max - y_min) * plot.height;
  };

  // Grid and tick labels.
  set_font(cr, 10.5 * ui);
  cairo_set_line_width(cr, 1.0);
  const double y_step = tick_step(y_max - y_min, 5);
  const bool y_scientific = axis_needs_scientific(y_min, y_max);
  for (double y = std::ceil(y_min / y_step) * y_step; y <= y_max + 1e-12 * y_step; y += y_step) {
    const double v = std::round(to_v(y)) + 0.5;
    set_source(cr, rgb_hex(0xe1e4e8));
    cairo_move_to(cr, plot.x, v);
    cairo_line_to(cr, plot.x + plot.width, v);
    cairo_stroke(cr);
    const std::string label = tick_label(y, y_step, y_scientific);
    const auto e = extents_of(cr, label);
    set_source(cr, rgb_hex(0x57606a));
    cairo_move_to(cr, plot.x - e.x_advance - 5.0 * ui, v + 4.0 * ui);
    cairo_show_text(cr, label.c_str());
  }
  const double x_step = std::max(1.0, tick_step(x_max - x_min, 8));
  for (double x = std::ceil(x_min / x_step) * x_step; x <= x_max + 1e-9; x += x_step) {
    const double u = std::round(to_u(x)) + 0.5;
    set_source(cr, rgb_hex(0xe1e4e8));
    cairo_move_to(cr, u, plot.y);
    cairo_line_to(cr, u, plot.y + plot.height);
    cairo_stroke(cr);
    const std::string label = tick_label(x, x_step, false);
    const auto e = extents_of(cr, label);
    set_source(cr, rgb_hex(0x57606a));
    cairo_move_to(cr, u - 0.5 * e.x_advance, plot.y + plot.height + 15.0 * ui);
    cairo_show_text(cr, label.c_str());
  }
  set_source(cr, rgb_hex(0x57606a));
  const std::string x_label = "epoch";
  const auto xe = extents_of(cr, x_label);
  cairo_move_to(cr, plot.x + 0.5 * (plot.width - xe.x_advance), plot.y + plot.height + 29.0 * ui);
  cairo_show_text(cr, x_label.c_str());

  // Curves, clipped to the plot area.
  cairo_save(cr);
  cairo_rectangle(cr, plot.x, plot.y, plot.width, plot.height);
  cairo_clip(cr);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  for (size_t run_idx = 0; run_idx < runs.size(); ++run_idx) {
    const RunHistory& run = runs[run_idx];
    const Rgb color = run_color(run_idx);
    const bool markers = run.epochs.size() <= 40;
    for (const auto& series : spec.series) {
      if (series.dashed) {
        const std::array<double, 2> dashes = {6.0 * ui, 4.0 * ui};
        cairo_set_dash(cr, dashes.data(), 2, 0.0);
      } else {
        cairo_set_dash(cr, nullptr, 0, 0.0);
      }
      set_source(cr, color, series.dashed ? 0.8 : 1.0);
      cairo_set_line_width(cr, 2.0 * ui);
      bool pen_down = false;
      for (const auto& record : run.epochs) {
        const auto value = series.get(record);
        if (!value) continue;  // an epoch without validation: the line joins its neighbours
        if (!std::isfinite(*value)) {
          pen_down = false;  // a gap where the value is NaN (null in the file)
          continue;
        }
        const double u = to_u(epoch_axis(record));
        const double v = to_v(*value);
        if (pen_down) {
          cairo_line_to(cr, u, v);
        } else {
          cairo_move_to(cr, u, v);
          pen_down = true;
        }
      }
      cairo_stroke(cr);
      cairo_set_dash(cr, nullptr, 0, 0.0);
      if (markers) {
        for (const auto& record : run.epochs) {
          const auto value = series.get(record);
          if (!value || !std::isfinite(*value)) continue;
          cairo_arc(cr, to_u(epoch_axis(record)), to_v(*value), 2.2 * ui, 0.0,
                    2.0 * std::numbers::pi);
          cairo_fill(cr);
        }
      }
    }
    if (spec.mark_best) {
      // "best" flags each epoch that improved on the earlier ones; the last of them is the
      // run's best checkpoint.
      const EpochRecord* best = nullptr;
      for (const auto& record : run.epochs) {
        if (record.best) best = &record;
      }
      if (best != nullptr) {
        const EpochRecord& record = *best;
        const auto value = spec.series.front().get(record);
        if (!value || !std::isfinite(*value)) continue;
        const double u = to_u(epoch_axis(record));
        const double v = to_v(*value);
        cairo_arc(cr, u, v, 5.0 * ui, 0.0, 2.0 * std::numbers::pi);
        set_source(cr, rgb_hex(0xffffff));
        cairo_fill_preserve(cr);
        set_source(cr, color);
        cairo_set_line_width(cr, 2.0 * ui);
        cairo_stroke(cr);
      }
    }
  }
  cairo_restore(cr);
  set_source(cr, rgb_hex(0x8c959f));
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, std::round(plot.x) + 0.5, std::round(plot.y) + 0.5, std::round(plot.width),
                  std::round(plot.height));
  cairo_stroke(cr);
}

}  // namespace

void draw_run_curves(Canvas& canvas, std::span<const RunHistory> runs) {
  JP_CHECK(!runs.empty(), "draw_run_curves: no runs");
  cairo_t* cr = canvas.cr();
  const double width = canvas.width();
  const double height = canvas.height();
  const double ui = std::clamp(std::min(width, height) / 800.0, 0.6, 3.0);
  set_source(cr, rgb_hex(0xffffff));
  cairo_paint(cr);

  // Legend: one swatch per run, then the best epoch's marker explained, in as many rows as the
  // width needs (the items are laid out first, then drawn).
  set_font(cr, 12.0 * ui);
  const double row_h = 26.0 * ui;
  const double margin = 12.0 * ui;
  struct LegendItem {
    std::string text;
    double x = 0, y = 0;  // swatch start, row centre
  };
  std::vector<LegendItem> items;
  for (const auto& run : runs) {
    items.push_back({run.name + " (" + std::to_string(run.epochs.size()) + " epochs)"});
  }
  items.push_back({"best epoch"});
  double cursor = margin;
  double row_y = 0.5 * row_h + 2.0 * ui;
  for (auto& item : items) {
    const double item_w = 28.0 * ui + extents_of(cr, item.text).x_advance;
    if (cursor > margin && cursor + item_w > width - margin) {
      cursor = margin;
      row_y += row_h;
    }
    item.x = cursor;
    item.y = row_y;
    cursor += item_w + 22.0 * ui;
  }
  const double legend_h = row_y + 0.5 * row_h;
  for (size_t i = 0; i < items.size(); ++i) {
    const auto& item = items[i];
    if (i < runs.size()) {
      set_source(cr, run_color(i));
      cairo_set_line_width(cr, 3.0 * ui);
      cairo_move_to(cr, item.x, item.y);
      cairo_line_to(cr, item.x + 22.0 * ui, item.y);
      cairo_stroke(cr);
    } else {
      cairo_new_path(cr);
      cairo_arc(cr, item.x + 11.0 * ui, item.y, 5.0 * ui, 0.0, 2.0 * std::numbers::pi);
      set_source(cr, rgb_hex(0xffffff));
      cairo_fill_preserve(cr);
      set_source(cr, kText);
      cairo_set_line_width(cr, 2.0 * ui);
      cairo_stroke(cr);
    }
    set_source(cr, kText);
    cairo_move_to(cr, item.x + 28.0 * ui, item.y + 4.0 * ui);
    cairo_show_text(cr, item.text.c_str());
  }

  const std::vector<PanelSpec> specs = panel_specs();
  const int cols = width >= height ? 3 : 2;
  const int rows = (static_cast<int>(specs.size()) + cols - 1) / cols;
  const double pad = 14.0 * ui;
  const double cell_w = (width - pad * (cols + 1)) / cols;
  const double cell_h = (height - legend_h - pad * (rows + 1)) / rows;
  for (size_t i = 0; i < specs.size(); ++i) {
    const int row = static_cast<int>(i) / cols;
    const int col = static_cast<int>(i) % cols;
    const PixelRect cell{pad + col * (cell_w + pad), legend_h + pad + row * (cell_h + pad), cell_w,
                         cell_h};
    draw_panel(cr, cell, specs[i], runs, ui);
  }
}

Status render_run_curves(const std::filesystem::path& path, std::span<const RunHistory> runs,
                         const CurvePlotOptions& options) {
  JP_ASSIGN_OR_RETURN(Canvas canvas, Canvas::for_file(path, options.width, options.height));
  draw_run_curves(canvas, runs);
  return canvas.finish();
}

}  // namespace jp::render
