// The world-to-image transform of one figure panel: city frame (x east, y north, metres) to
// image pixels (u right, v down), with one scale for both axes.
#pragma once

#include <algorithm>

namespace jp::render {

// An axis-aligned box, city frame, m.
struct WorldBox {
  double min_x = 0.0;
  double min_y = 0.0;
  double max_x = 0.0;
  double max_y = 0.0;
  double width() const { return max_x - min_x; }
  double height() const { return max_y - min_y; }
};

// A rectangle in image pixels.
struct PixelRect {
  double x = 0.0;
  double y = 0.0;
  double width = 0.0;
  double height = 0.0;
};

struct ImagePoint {
  double u = 0.0;  // px, right
  double v = 0.0;  // px, down
};

struct ViewTransform {
  double pixels_per_m = 1.0;
  double center_x_W = 0.0;  // world point shown at the panel centre, m
  double center_y_W = 0.0;
  double center_u = 0.0;    // panel centre, px
  double center_v = 0.0;

  ImagePoint to_image(double x_W, double y_W) const {
    return {center_u + (x_W - center_x_W) * pixels_per_m,
            center_v - (y_W - center_y_W) * pixels_per_m};
  }
  // The world box the panel shows.
  WorldBox visible_box(const PixelRect& panel) const;
};

// The transform that shows `box` as large as possible inside `panel` (aspect kept, box centred).
// A degenerate box is widened to `min_extent_m` first.
ViewTransform fit_view(const WorldBox& box, const PixelRect& panel, double min_extent_m = 1.0);

}  // namespace jp::render
