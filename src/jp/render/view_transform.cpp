#include "jp/render/view_transform.h"

#include "jp/core/check.h"

namespace jp::render {

WorldBox ViewTransform::visible_box(const PixelRect& panel) const {
  const double half_w = 0.5 * panel.width / pixels_per_m;
  const double half_h = 0.5 * panel.height / pixels_per_m;
  const double cx = center_x_W + (panel.x + 0.5 * panel.width - center_u) / pixels_per_m;
  const double cy = center_y_W - (panel.y + 0.5 * panel.height - center_v) / pixels_per_m;
  return {cx - half_w, cy - half_h, cx + half_w, cy + half_h};
}

ViewTransform fit_view(const WorldBox& box, const PixelRect& panel, double min_extent_m) {
  JP_CHECK(panel.width > 0 && panel.height > 0, "fit_view: empty panel");
  JP_CHECK(min_extent_m > 0, "fit_view: min_extent_m must be positive");
  const double width_m = std::max(box.width(), min_extent_m);
  const double height_m = std::max(box.height(), min_extent_m);
  ViewTransform view;
  view.pixels_per_m = std::min(panel.width / width_m, panel.height / height_m);
  view.center_x_W = 0.5 * (box.min_x + box.max_x);
  view.center_y_W = 0.5 * (box.min_y + box.max_y);
  view.center_u = panel.x + 0.5 * panel.width;
  view.center_v = panel.y + 0.5 * panel.height;
  return view;
}

}  // namespace jp::render
