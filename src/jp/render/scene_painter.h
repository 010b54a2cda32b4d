// Paints one scene panel: the static map (drivable areas, pedestrian crossings, faint lane
// centerlines, lane boundaries styled by their AV2 mark type), every track's observed history
// fading with age, the footprints at the current step (oriented, sized by object type; focal and
// scored agents in their own colours), ground-truth futures in black and one predicted world
// with a colour gradient over time, one colour per agent (paper Fig. 2). Map and agents are drawn
// in pixel space through a ViewTransform, so line widths and text do not scale with the zoom.
#pragma once

#include <cairo.h>

#include <span>
#include <string>
#include <string_view>
#include <unordered_map>

#include "jp/av2/scenario.h"
#include "jp/av2/static_map.h"
#include "jp/eval/forecast.h"
#include "jp/render/color.h"
#include "jp/render/view_transform.h"

namespace jp::render {

struct SceneStyle {
  bool centerlines = true;       // faint lane centerlines
  bool other_histories = true;   // histories of unscored tracks
  double ui_scale = 1.0;         // multiplies pixel line widths, markers and text
};

// One colour per scored agent, stable whether or not a forecast is drawn: the scenario's scored
// tracks in Scenario::scored_tracks() order (focal first), then further forecast tracks.
class AgentPalette {
 public:
  AgentPalette(const av2::Scenario& scenario, const eval::Forecast* forecast);
  // Index into agent_color(), or -1 for an agent that is neither scored nor forecast.
  int index_of(std::string_view track_id) const;
  bool is_highlighted(std::string_view track_id) const { return index_of(track_id) >= 0; }
  Rgb color_of(std::string_view track_id) const;

 private:
  std::unordered_map<std::string, int> index_;
};

// Footprint of an object type, m (the av2 visualiser's estimates where it has one).
struct FootprintSize {
  double length_m = 0.0;
  double width_m = 0.0;
  bool is_disc = false;  // pedestrians: a disc of diameter width_m
};
FootprintSize footprint_size(av2::ObjectType type);

// The world box a figure should show: the observed history, ground-truth future and predicted
// worlds `worlds` of the highlighted agents, grown by a margin (the larger of margin_m and 10 %
// of the extent), at least min_extent_m on each side and at most max_extent_m (then centred on
// the focal agent's current position, so one absurd prediction cannot shrink the scene away).
struct FocusOptions {
  double margin_m = 10.0;
  double min_extent_m = 50.0;
  double max_extent_m = 400.0;
};
WorldBox focus_box(const av2::Scenario& scenario, const eval::Forecast* forecast,
                   std::span<const int> worlds, const FocusOptions& options = {});

struct ScenePanel {
  const av2::Scenario* scenario = nullptr;
  const av2::StaticMap* map = nullptr;
  const eval::Forecast* forecast = nullptr;  // may be null
  int world_idx = -1;                        // world of `forecast` to draw; -1 = none
};

// Draws the panel clipped to `panel` (background, map, agents, GT, prediction, scale bar and axis
// indicator). The forecast's tracks must exist in the scenario (check_forecast_matches).
void paint_scene_panel(cairo_t* cr, const PixelRect& panel, const ViewTransform& view,
                       const ScenePanel& content, const AgentPalette& palette,
                       const SceneStyle& style = {});

}  // namespace jp::render
