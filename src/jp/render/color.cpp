#include "jp/render/color.h"

#include <algorithm>
#include <array>

namespace jp::render {

Rgb mix(Rgb a, Rgb b, double t) {
  return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t};
}

Rgb agent_color(int scored_idx) {
  // Blue, purple, green, sky blue, crimson, olive, ... (the focal owns orange).
  static constexpr std::array<Rgb, 9> kCycle = {
      rgb_hex(0x1c64d6), rgb_hex(0x9c36b5), rgb_hex(0x0b9c76), rgb_hex(0x2fa8e0),
      rgb_hex(0xc2255c), rgb_hex(0x5c940d), rgb_hex(0x6741d9), rgb_hex(0x0c8599),
      rgb_hex(0xa61e4d)};
  if (scored_idx <= 0) return kFocal;
  return kCycle[static_cast<size_t>(scored_idx - 1) % kCycle.size()];
}

Rgb prediction_color(Rgb base, double t) {
  t = std::clamp(t, 0.0, 1.0);
  const Rgb dark = mix(base, rgb_hex(0x000000), 0.25);
  const Rgb light = mix(base, rgb_hex(0xffffff), 0.6);
  return mix(dark, light, t);
}

void set_source(cairo_t* cr, Rgb color, double alpha) {
  cairo_set_source_rgba(cr, color.r, color.g, color.b, alpha);
}

}  // namespace jp::render
