#include "jp/render/scene_painter.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "jp/core/check.h"

namespace jp::render {

namespace {

using av2::LaneMarkType;

// Drawing primitives --------------------------------------------------------------------------

struct BoxBuilder {
  double min_x = std::numeric_limits<double>::infinity();
  double min_y = std::numeric_limits<double>::infinity();
  double max_x = -std::numeric_limits<double>::infinity();
  double max_y = -std::numeric_limits<double>::infinity();
  void add(double x, double y) {
    min_x = std::min(min_x, x);
    min_y = std::min(min_y, y);
    max_x = std::max(max_x, x);
    max_y = std::max(max_y, y);
  }
  bool empty() const { return !(min_x <= max_x); }
};

bool overlaps(const WorldBox& a, const BoxBuilder& b) {
  return !(b.max_x < a.min_x || b.min_x > a.max_x || b.max_y < a.min_y || b.min_y > a.max_y);
}

template <typename Points>
BoxBuilder bounds_of(const Points& points) {
  BoxBuilder box;
  for (const auto& p : points) box.add(p.x, p.y);
  return box;
}

std::vector<ImagePoint> to_image(const ViewTransform& view, const std::vector<av2::Point3>& pts) {
  std::vector<ImagePoint> out;
  out.reserve(pts.size());
  for (const auto& p : pts) out.push_back(view.to_image(p.x, p.y));
  return out;
}

void trace_polyline(cairo_t* cr, std::span<const ImagePoint> pts) {
  if (pts.empty()) return;
  cairo_move_to(cr, pts[0].u, pts[0].v);
  for (size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr, pts[i].u, pts[i].v);
}

// The polyline shifted sideways by `offset_px` (positive: to the left of the direction of
// travel on screen), vertex normals averaged over the adjacent segments.
std::vector<ImagePoint> offset_polyline(std::span<const ImagePoint> pts, double offset_px) {
  std::vector<ImagePoint> out(pts.begin(), pts.end());
  if (pts.size() < 2) return out;
  const auto segment_normal = [&](size_t i) {
    const double du = pts[i + 1].u - pts[i].u;
    const double dv = pts[i + 1].v - pts[i].v;
    const double len = std::hypot(du, dv);
    if (len < 1e-9) return ImagePoint{0.0, 0.0};
    return ImagePoint{dv / len, -du / len};  // left normal in image space (v points down)
  };
  for (size_t i = 0; i < pts.size(); ++i) {
    ImagePoint n{0.0, 0.0};
    if (i > 0) {
      const ImagePoint a = segment_normal(i - 1);
      n.u += a.u;
      n.v += a.v;
    }
    if (i + 1 < pts.size()) {
      const ImagePoint b = segment_normal(i);
      n.u += b.u;
      n.v += b.v;
    }
    const double len = std::hypot(n.u, n.v);
    if (len < 1e-9) continue;
    out[i].u += n.u / len * offset_px;
    out[i].v += n.v / len * offset_px;
  }
  return out;
}

// Lane boundary styles (av2-spec.md §3.2) -----------------------------------------------------

enum class Stroke { kSolid, kDashed };

struct MarkStyle {
  Rgb color = kLaneWhite;
  int num_lines = 0;  // 0: not drawn, 1: single, 2: double
  std::array<Stroke, 2> strokes = {Stroke::kSolid, Stroke::kSolid};  // left, right line
};

MarkStyle mark_style(LaneMarkType type) {
  switch (type) {
    case LaneMarkType::kDashSolidYellow:
      return {kLaneYellow, 2, {Stroke::kDashed, Stroke::kSolid}};
    case LaneMarkType::kDashSolidWhite:
      return {kLaneWhite, 2, {Stroke::kDashed, Stroke::kSolid}};
    case LaneMarkType::kDashedWhite:
      return {kLaneWhite, 1, {Stroke::kDashed, Stroke::kDashed}};
    case LaneMarkType::kDashedYellow:
      return {kLaneYellow, 1, {Stroke::kDashed, Stroke::kDashed}};
    case LaneMarkType::kDoubleSolidYellow:
      return {kLaneYellow, 2, {Stroke::kSolid, Stroke::kSolid}};
    case LaneMarkType::kDoubleSolidWhite:
      return {kLaneWhite, 2, {Stroke::kSolid, Stroke::kSolid}};
    case LaneMarkType::kDoubleDashYellow:
      return {kLaneYellow, 2, {Stroke::kDashed, Stroke::kDashed}};
    case LaneMarkType::kDoubleDashWhite:
      return {kLaneWhite, 2, {Stroke::kDashed, Stroke::kDashed}};
    case LaneMarkType::kSolidYellow:
      return {kLaneYellow, 1, {Stroke::kSolid, Stroke::kSolid}};
    case LaneMarkType::kSolidWhite:
      return {kLaneWhite, 1, {Stroke::kSolid, Stroke::kSolid}};
    case LaneMarkType::kSolidDashWhite:
      return {kLaneWhite, 2, {Stroke::kSolid, Stroke::kDashed}};
    case LaneMarkType::kSolidDashYellow:
      return {kLaneYellow, 2, {Stroke::kSolid, Stroke::kDashed}};
    case LaneMarkType::kSolidBlue:
      return {kLaneBlue, 1, {Stroke::kSolid, Stroke::kSolid}};
    case LaneMarkType::kUnknown:
      return {kLaneUnmarked, 1, {Stroke::kSolid, Stroke::kSolid}};
    case LaneMarkType::kNone:
      break;
  }
  return {};
}

struct PaintContext {
  cairo_t* cr = nullptr;
  const ViewTransform* view = nullptr;
  WorldBox visible;
  double ppm = 1.0;  // pixels per metre
  double ui = 1.0;   // ui scale
};

void set_dash(cairo_t* cr, Stroke stroke, double ppm) {
  if (stroke == Stroke::kSolid) {
    cairo_set_dash(cr, nullptr, 0, 0.0);
    return;
  }
  // 3 m dashes with 4 m gaps, never below a few pixels so they stay visible when zoomed out.
  const std::array<double, 2> dashes = {std::max(3.0 * ppm, 4.0), std::max(4.0 * ppm, 4.0)};
  cairo_set_dash(cr, dashes.data(), 2, 0.0);
}

void paint_boundary(const PaintContext& ctx, const std::vector<av2::Point3>& boundary,
                    LaneMarkType type) {
  const MarkStyle style = mark_style(type);
  if (style.num_lines == 0) return;
  cairo_t* cr = ctx.cr;
  const std::vector<ImagePoint> pts = to_image(*ctx.view, boundary);
  const bool faint = type == LaneMarkType::kUnknown;
  const double width = faint ? std::clamp(0.08 * ctx.ppm, 0.5, 1.2)
                             : std::clamp(0.15 * ctx.ppm, 0.9, 2.6);
  cairo_set_line_width(cr, width);
  set_source(cr, style.color, faint ? 0.7 : 1.0);
  if (style.num_lines == 1) {
    set_dash(cr, style.strokes[0], ctx.ppm);
    trace_polyline(cr, pts);
    cairo_stroke(cr);
  } else {
    const double offset = std::max(0.12 * ctx.ppm, 0.5 * width + 0.6);
    for (int line = 0; line < 2; ++line) {
      set_dash(cr, style.strokes[line], ctx.ppm);
      trace_polyline(cr, offset_polyline(pts, line == 0 ? offset : -offset));
      cairo_stroke(cr);
    }
  }
  cairo_set_dash(cr, nullptr, 0, 0.0);
}

void paint_crossing(const PaintContext& ctx, const av2::PedestrianCrossing& crossing,
                    const std::vector<av2::Point3>& polygon) {
  cairo_t* cr = ctx.cr;
  cairo_save(cr);
  trace_polyline(cr, to_image(*ctx.view, polygon));
  cairo_close_path(cr);
  set_source(cr, kDrivableArea);
  cairo_fill_preserve(cr);
  cairo_clip(cr);
  // Zebra bars across the crossing's edges (edge1 and edge2 run in the walking direction),
  // 0.6 m wide every 1.2 m along them.
  const ImagePoint a = ctx.view->to_image(crossing.edge1_W[0].x, crossing.edge1_W[0].y);
  const ImagePoint b = ctx.view->to_image(crossing.edge1_W[1].x, crossing.edge1_W[1].y);
  double du = b.u - a.u;
  double dv = b.v - a.v;
  const double len = std::hypot(du, dv);
  if (len > 1e-9) {
    du /= len;
    dv /= len;
    const double nu = -dv;
    const double nv = du;
    double along_lo = std::numeric_limits<double>::infinity();
    double along_hi = -along_lo;
    double across_lo = along_lo;
    double across_hi = -along_lo;
    for (const auto& p : polygon) {
      const ImagePoint q = ctx.view->to_image(p.x, p.y);
      const double across = (q.u - a.u) * nu + (q.v - a.v) * nv;
      const double along = (q.u - a.u) * du + (q.v - a.v) * dv;
      across_lo = std::min(across_lo, across);
      across_hi = std::max(across_hi, across);
      along_lo = std::min(along_lo, along);
      along_hi = std::max(along_hi, along);
    }
    const double period = std::max(1.2 * ctx.ppm, 3.0);
    set_source(cr, kCrossing, 0.9);
    cairo_set_line_width(cr, 0.5 * period);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    for (double s = along_lo + 0.25 * period; s < along_hi; s += period) {
      cairo_move_to(cr, a.u + du * s + nu * across_lo, a.v + dv * s + nv * across_lo);
      cairo_line_to(cr, a.u + du * s + nu * across_hi, a.v + dv * s + nv * across_hi);
    }
    cairo_stroke(cr);
  }
  cairo_restore(cr);
}

void paint_map(const PaintContext& ctx, const av2::StaticMap& map, const SceneStyle& style) {
  cairo_t* cr = ctx.cr;
  set_source(cr, kDrivableArea);
  for (size_t i = 0; i < map.drivable_areas().size(); ++i) {
    const auto& area = map.drivable_areas()[i];
    if (!overlaps(ctx.visible, bounds_of(area.boundary_W))) continue;
    trace_polyline(cr, to_image(*ctx.view, area.boundary_W));
    cairo_close_path(cr);
  }
  cairo_set_fill_rule(cr, CAIRO_FILL_RULE_WINDING);
  cairo_fill(cr);

  for (size_t i = 0; i < map.pedestrian_crossings().size(); ++i) {
    const auto polygon = map.crossing_polygon(i);
    if (!overlaps(ctx.visible, bounds_of(polygon))) continue;
    paint_crossing(ctx, map.pedestrian_crossings()[i], polygon);
  }

  const auto& lanes = map.lane_segments();
  std::vector<uint8_t> visible(lanes.size(), 0);
  for (size_t i = 0; i < lanes.size(); ++i) {
    BoxBuilder box = bounds_of(lanes[i].left_boundary_W);
    for (const auto& p : lanes[i].right_boundary_W) box.add(p.x, p.y);
    visible[i] = overlaps(ctx.visible, box) ? 1 : 0;
  }
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  if (style.centerlines) {
    cairo_set_line_width(cr, std::clamp(0.08 * ctx.ppm, 0.6, 1.2) * ctx.ui);
    set_source(cr, kCenterline, 0.35);
    for (size_t i = 0; i < lanes.size(); ++i) {
      if (!visible[i]) continue;
      trace_polyline(cr, to_image(*ctx.view, map.centerline(i).points_W));
    }
    cairo_stroke(cr);
  }
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  for (size_t i = 0; i < lanes.size(); ++i) {
    if (!visible[i]) continue;
    paint_boundary(ctx, lanes[i].left_boundary_W, lanes[i].left_mark_type);
    paint_boundary(ctx, lanes[i].right_boundary_W, lanes[i].right_mark_type);
  }
}

// Agents ----------------------------------------------------------------------------------------

// A stroke of consecutive points whose colour and opacity vary along it. Drawn as short runs of
// a few points, each stroked once with round joins, so fading lines stay smooth and cheap.
struct GradientStyle {
  double width_px = 2.0;
  int run_length = 4;
};

template <typename ColorAt>
void paint_gradient(cairo_t* cr, std::span<const ImagePoint> pts, const GradientStyle& style,
                    ColorAt color_at) {
  if (pts.size() < 2) return;
  cairo_set_line_width(cr, style.width_px);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  const size_t run = static_cast<size_t>(std::max(style.run_length, 1));
  for (size_t begin = 0; begin + 1 < pts.size(); begin += run) {
    const size_t end = std::min(begin + run, pts.size() - 1);
    const double t = 0.5 * static_cast<double>(begin + end) / static_cast<double>(pts.size() - 1);
    const auto [color, alpha] = color_at(t);
    set_source(cr, color, alpha);
    trace_polyline(cr, pts.subspan(begin, end - begin + 1));
    cairo_stroke(cr);
  }
}

struct HistoryPoints {
  std::vector<ImagePoint> pts;
  std::vector<int> steps;
};

HistoryPoints observed_history(const ViewTransform& view, const av2::Track& track) {
  HistoryPoints h;
  for (const auto& state : track.states) {
    if (state.timestep > av2::kCurrentStep) break;
    h.pts.push_back(view.to_image(state.x_W, state.y_W));
    h.steps.push_back(state.timestep);
  }
  return h;
}

void paint_history(cairo_t* cr, const HistoryPoints& h, Rgb color, double width_px,
                   double max_alpha) {
  if (h.pts.size() < 2) return;
  // Opacity grows linearly with the timestep: 5 s ago nearly transparent, now opaque.
  cairo_set_line_width(cr, width_px);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  constexpr size_t kRun = 5;
  for (size_t begin = 0; begin + 1 < h.pts.size(); begin += kRun) {
    const size_t end = std::min(begin + kRun, h.pts.size() - 1);
    const double age_frac =
        static_cast<double>(h.steps[end]) / static_cast<double>(av2::kCurrentStep);
    set_source(cr, color, max_alpha * (0.12 + 0.88 * age_frac));
    trace_polyline(cr, std::span<const ImagePoint>(h.pts).subspan(begin, end - begin + 1));
    cairo_stroke(cr);
  }
}

void paint_footprint(const PaintContext& ctx, const av2::Track& track,
                     const av2::ObjectState& state, Rgb fill, bool highlighted, bool focal) {
  cairo_t* cr = ctx.cr;
  const FootprintSize size = footprint_size(track.object_type);
  const ImagePoint c = ctx.view->to_image(state.x_W, state.y_W);
  const double outline = (highlighted ? 1.4 : 0.8) * ctx.ui;
  const Rgb edge = highlighted ? mix(fill, rgb_hex(0x000000), 0.55) : rgb_hex(0x2b2f36);
  if (focal) {
    // A soft halo so the focal agent is found at a glance.
    const double r = std::max(0.5 * size.length_m * ctx.ppm, 4.0 * ctx.ui) + 5.0 * ctx.ui;
    set_source(cr, fill, 0.28);
    cairo_arc(cr, c.u, c.v, r, 0.0, 2.0 * std::numbers::pi);
    cairo_fill(cr);
  }
  if (size.is_disc) {
    const double r = std::max(0.5 * size.width_m * ctx.ppm, 2.5 * ctx.ui);
    cairo_arc(cr, c.u, c.v, r, 0.0, 2.0 * std::numbers::pi);
    set_source(cr, fill);
    cairo_fill_preserve(cr);
    set_source(cr, edge);
    cairo_set_line_width(cr, outline);
    cairo_stroke(cr);
    return;
  }
  const double half_l = std::max(0.5 * size.length_m * ctx.ppm, 2.5 * ctx.ui);
  const double half_w = std::max(0.5 * size.width_m * ctx.ppm, 1.5 * ctx.ui);
  cairo_save(cr);
  cairo_translate(cr, c.u, c.v);
  cairo_rotate(cr, -state.heading_W);  // image v points down: counter-clockwise turns negative
  cairo_rectangle(cr, -half_l, -half_w, 2.0 * half_l, 2.0 * half_w);
  set_source(cr, fill);
  cairo_fill_preserve(cr);
  set_source(cr, edge);
  cairo_set_line_width(cr, outline);
  cairo_stroke(cr);
  if (!is_static_type(track.object_type)) {
    // Heading: a wedge in the front quarter, clear of the centre pixel.
    const double tip = half_l - outline;
    const double base = half_l * 0.45;
    cairo_move_to(cr, tip, 0.0);
    cairo_line_to(cr, base, -half_w * 0.7);
    cairo_line_to(cr, base, half_w * 0.7);
    cairo_close_path(cr);
    set_source(cr, mix(fill, rgb_hex(0xffffff), 0.65));
    cairo_fill(cr);
  }
  cairo_restore(cr);
}

std::vector<ImagePoint> future_points(const ViewTransform& view, const ImagePoint& start,
                                      std::span<const double> traj_W, int num_steps) {
  std::vector<ImagePoint> pts;
  pts.reserve(static_cast<size_t>(num_steps) + 1);
  pts.push_back(start);
  for (int t = 0; t < num_steps; ++t) pts.push_back(view.to_image(traj_W[2 * t], traj_W[2 * t + 1]));
  return pts;
}

void paint_end_marker(cairo_t* cr, const ImagePoint& p, Rgb color, double radius) {
  cairo_arc(cr, p.u, p.v, radius, 0.0, 2.0 * std::numbers::pi);
  set_source(cr, color);
  cairo_fill_preserve(cr);
  set_source(cr, rgb_hex(0xffffff), 0.9);
  cairo_set_line_width(cr, 0.8);
  cairo_stroke(cr);
}

// Scale bar and axis indicator ------------------------------------------------------------------

double nice_length(double max_m) {
  static constexpr std::array<double, 12> kSteps = {1, 2, 5, 10, 20, 25, 50, 100, 200, 250, 500, 1000};
  double best = kSteps[0];
  for (double s : kSteps) {
    if (s <= max_m) best = s;
  }
  return best;
}

void set_font(cairo_t* cr, double size_px, bool bold = false) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size_px);
}

void text_with_halo(cairo_t* cr, double u, double v, const std::string& text, Rgb color) {
  cairo_move_to(cr, u, v);
  cairo_text_path(cr, text.c_str());
  set_source(cr, rgb_hex(0xffffff), 0.85);
  cairo_set_line_width(cr, 3.0);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_stroke_preserve(cr);
  set_source(cr, color);
  cairo_fill(cr);
}

void paint_scale_bar(const PaintContext& ctx, const PixelRect& panel) {
  cairo_t* cr = ctx.cr;
  const double length_m = nice_length(0.22 * panel.width / ctx.ppm);
  const double length_px = length_m * ctx.ppm;
  const double pad = 12.0 * ctx.ui;
  const double x0 = panel.x + pad;
  const double y0 = panel.y + panel.height - pad;
  const double tick = 4.0 * ctx.ui;
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  for (int pass = 0; pass < 2; ++pass) {
    set_source(cr, pass == 0 ? rgb_hex(0xffffff) : kText, pass == 0 ? 0.85 : 1.0);
    cairo_set_line_width(cr, (pass == 0 ? 4.0 : 1.6) * ctx.ui);
    cairo_move_to(cr, x0, y0 - tick);
    cairo_line_to(cr, x0, y0);
    cairo_line_to(cr, x0 + length_px, y0);
    cairo_line_to(cr, x0 + length_px, y0 - tick);
    cairo_stroke(cr);
  }
  set_font(cr, 11.0 * ctx.ui);
  char label[32];
  std::snprintf(label, sizeof(label), "%g m", length_m);
  text_with_halo(cr, x0 + 3.0 * ctx.ui, y0 - 6.0 * ctx.ui, label, kText);
}

void paint_axes(const PaintContext& ctx, const PixelRect& panel) {
  cairo_t* cr = ctx.cr;
  const double arm = 22.0 * ctx.ui;
  const double pad = 14.0 * ctx.ui;
  const double ox = panel.x + panel.width - pad - arm;
  const double oy = panel.y + panel.height - pad;
  const auto arrow = [&](double dx, double dy) {
    const double head = 5.0 * ctx.ui;
    const double ex = ox + dx * arm;
    const double ey = oy + dy * arm;
    cairo_move_to(cr, ox, oy);
    cairo_line_to(cr, ex, ey);
    cairo_stroke(cr);
    cairo_move_to(cr, ex + dx * head, ey + dy * head);
    cairo_line_to(cr, ex - dy * head * 0.6, ey + dx * head * 0.6);
    cairo_line_to(cr, ex + dy * head * 0.6, ey - dx * head * 0.6);
    cairo_close_path(cr);
    cairo_fill(cr);
  };
  set_source(cr, kText);
  cairo_set_line_width(cr, 1.5 * ctx.ui);
  arrow(1.0, 0.0);
  arrow(0.0, -1.0);
  set_font(cr, 10.0 * ctx.ui, true);
  text_with_halo(cr, ox + arm + 1.0 * ctx.ui, oy - 5.0 * ctx.ui, "x", kText);
  text_with_halo(cr, ox + 4.0 * ctx.ui, oy - arm - 1.0 * ctx.ui, "y (N)", kText);
}

}  // namespace

// AgentPalette ----------------------------------------------------------------------------------

AgentPalette::AgentPalette(const av2::Scenario& scenario, const eval::Forecast* forecast) {
  int next = 0;
  for (const av2::Track* track : scenario.scored_tracks()) index_.emplace(track->track_id, next++);
  if (forecast != nullptr) {
    for (const auto& id : forecast->track_ids) {
      if (index_.emplace(id, next).second) ++next;
    }
  }
}

int AgentPalette::index_of(std::string_view track_id) const {
  const auto it = index_.find(std::string(track_id));
  return it == index_.end() ? -1 : it->second;
}

Rgb AgentPalette::color_of(std::string_view track_id) const {
  const int idx = index_of(track_id);
  return idx < 0 ? kOtherAgent : agent_color(idx);
}

FootprintSize footprint_size(av2::ObjectType type) {
  using av2::ObjectType;
  switch (type) {
    case ObjectType::kVehicle:
      return {4.0, 2.0, false};  // av2 visualiser: _ESTIMATED_VEHICLE_LENGTH_M / _WIDTH_M
    case ObjectType::kBus:
      return {12.0, 2.6, false};
    case ObjectType::kCyclist:
    case ObjectType::kMotorcyclist:
      return {2.0, 0.7, false};  // av2 visualiser: _ESTIMATED_CYCLIST_LENGTH_M / _WIDTH_M
    case ObjectType::kRiderlessBicycle:
      return {1.8, 0.6, false};
    case ObjectType::kPedestrian:
      return {0.7, 0.7, true};
    case ObjectType::kStatic:
    case ObjectType::kBackground:
    case ObjectType::kConstruction:
    case ObjectType::kUnknown:
      break;
  }
  return {1.0, 1.0, false};
}

WorldBox focus_box(const av2::Scenario& scenario, const eval::Forecast* forecast,
                   std::span<const int> worlds, const FocusOptions& options) {
  BoxBuilder box;
  const AgentPalette palette(scenario, forecast);
  for (const auto& track : scenario.tracks) {
    if (!palette.is_highlighted(track.track_id)) continue;
    for (const auto& state : track.states) box.add(state.x_W, state.y_W);
  }
  if (forecast != nullptr) {
    for (int world_idx : worlds) {
      if (world_idx < 0 || world_idx >= forecast->num_worlds) continue;
      for (int actor_idx = 0; actor_idx < forecast->num_actors(); ++actor_idx) {
        const auto traj = forecast->trajectory(world_idx, actor_idx);
        for (int t = 0; t < forecast->num_steps; ++t) box.add(traj[2 * t], traj[2 * t + 1]);
      }
    }
  }
  const av2::ObjectState* focal_now = scenario.focal_track().state_at(av2::kCurrentStep);
  if (focal_now == nullptr && !scenario.focal_track().states.empty()) {
    focal_now = &scenario.focal_track().states.back();
  }
  double cx = 0.0;
  double cy = 0.0;
  if (focal_now != nullptr) {
    cx = focal_now->x_W;
    cy = focal_now->y_W;
  }
  if (box.empty()) box.add(cx, cy);
  const double extent = std::max(box.max_x - box.min_x, box.max_y - box.min_y);
  const double margin = std::max(options.margin_m, 0.1 * extent);
  WorldBox out{box.min_x - margin, box.min_y - margin, box.max_x + margin, box.max_y + margin};
  const auto clamp_axis = [&](double& lo, double& hi, double focal) {
    const double mid = 0.5 * (lo + hi);
    if (hi - lo < options.min_extent_m) {
      lo = mid - 0.5 * options.min_extent_m;
      hi = mid + 0.5 * options.min_extent_m;
    } else if (hi - lo > options.max_extent_m) {
      lo = focal - 0.5 * options.max_extent_m;
      hi = focal + 0.5 * options.max_extent_m;
    }
  };
  clamp_axis(out.min_x, out.max_x, cx);
  clamp_axis(out.min_y, out.max_y, cy);
  return out;
}

void paint_scene_panel(cairo_t* cr, const PixelRect& panel, const ViewTransform& view,
                       const ScenePanel& content, const AgentPalette& palette,
                       const SceneStyle& style) {
  JP_CHECK(content.scenario != nullptr && content.map != nullptr,
           "paint_scene_panel: scenario and map are required");
  const av2::Scenario& scenario = *content.scenario;
  PaintContext ctx;
  ctx.cr = cr;
  ctx.view = &view;
  ctx.visible = view.visible_box(panel);
  ctx.ppm = view.pixels_per_m;
  ctx.ui = style.ui_scale;

  cairo_save(cr);
  cairo_rectangle(cr, panel.x, panel.y, panel.width, panel.height);
  cairo_clip(cr);
  set_source(cr, kBackground);
  cairo_paint(cr);
  paint_map(ctx, *content.map, style);

  // Histories: others first, highlighted agents on top.
  for (int pass = 0; pass < 2; ++pass) {
    for (const auto& track : scenario.tracks) {
      const bool highlighted = palette.is_highlighted(track.track_id);
      if (highlighted != (pass == 1)) continue;
      if (!highlighted && (!style.other_histories || is_static_type(track.object_type))) continue;
      const HistoryPoints h = observed_history(view, track);
      if (highlighted) {
        paint_history(cr, h, palette.color_of(track.track_id), 2.6 * ctx.ui, 0.95);
      } else {
        paint_history(cr, h, kOtherAgent, 1.4 * ctx.ui, 0.6);
      }
    }
  }

  // The predicted world: one colour per agent, darker now and lighter at the horizon.
  const eval::Forecast* forecast = content.forecast;
  if (forecast != nullptr && content.world_idx >= 0) {
    JP_CHECK(content.world_idx < forecast->num_worlds, "world ", content.world_idx,
             " out of range");
    for (int actor_idx = 0; actor_idx < forecast->num_actors(); ++actor_idx) {
      const std::string& id = forecast->track_ids[static_cast<size_t>(actor_idx)];
      const av2::Track* track = scenario.find_track(id);
      JP_CHECK(track != nullptr, "forecast track ", id, " is not in the scenario");
      const auto traj = forecast->trajectory(content.world_idx, actor_idx);
      const av2::ObjectState* now = track->state_at(av2::kCurrentStep);
      const ImagePoint start = now != nullptr ? view.to_image(now->x_W, now->y_W)
                                              : view.to_image(traj[0], traj[1]);
      const auto pts = future_points(view, start, traj, forecast->num_steps);
      const Rgb base = palette.color_of(id);
      paint_gradient(cr, pts, {3.0 * ctx.ui, 3}, [&](double t) {
        return std::pair<Rgb, double>{prediction_color(base, t), 0.95};
      });
      paint_end_marker(cr, pts.back(), prediction_color(base, 1.0), 3.2 * ctx.ui);
    }
  }

  // Ground-truth futures of the highlighted agents in black, over the prediction so that a
  // prediction on the truth shows as a coloured line with a black core.
  for (const auto& track : scenario.tracks) {
    if (!palette.is_highlighted(track.track_id)) continue;
    const av2::ObjectState* now = track.state_at(av2::kCurrentStep);
    std::vector<ImagePoint> pts;
    if (now != nullptr) pts.push_back(view.to_image(now->x_W, now->y_W));
    for (const auto& state : track.states) {
      if (state.timestep > av2::kCurrentStep) pts.push_back(view.to_image(state.x_W, state.y_W));
    }
    if (pts.size() < 2) continue;
    set_source(cr, kGroundTruth, 0.85);
    cairo_set_line_width(cr, 1.2 * ctx.ui);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    trace_polyline(cr, pts);
    cairo_stroke(cr);
    cairo_arc(cr, pts.back().u, pts.back().v, 2.2 * ctx.ui, 0.0, 2.0 * std::numbers::pi);
    cairo_fill(cr);
  }

  // Footprints at the current step: others, then scored, then the focal on top.
  for (int pass = 0; pass < 3; ++pass) {
    for (const auto& track : scenario.tracks) {
      const av2::ObjectState* now = track.state_at(av2::kCurrentStep);
      if (now == nullptr) continue;
      const int idx = palette.index_of(track.track_id);
      const bool focal = track.track_id == scenario.focal_track_id;
      const int track_pass = focal ? 2 : (idx >= 0 ? 1 : 0);
      if (track_pass != pass) continue;
      const Rgb fill = idx >= 0 ? palette.color_of(track.track_id)
                                : (is_static_type(track.object_type) ? kStaticAgent : kOtherAgent);
      paint_footprint(ctx, track, *now, focal ? kFocal : fill, idx >= 0, focal);
    }
  }

  paint_scale_bar(ctx, panel);
  paint_axes(ctx, panel);
  cairo_restore(cr);
}

}  // namespace jp::render
