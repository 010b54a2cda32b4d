// Colours of the figures: a small palette chosen to stay distinguishable on the grey road
// surface and for common colour-vision deficiencies (Okabe-Ito based), plus helpers.
#pragma once

#include <cairo.h>

#include <cstdint>

namespace jp::render {

struct Rgb {
  double r = 0.0;  // 0..1
  double g = 0.0;
  double b = 0.0;
};

// 0xRRGGBB -> Rgb.
constexpr Rgb rgb_hex(uint32_t hex) {
  return {((hex >> 16) & 0xff) / 255.0, ((hex >> 8) & 0xff) / 255.0, (hex & 0xff) / 255.0};
}

// Linear blend: t = 0 gives a, t = 1 gives b.
Rgb mix(Rgb a, Rgb b, double t);

// Colour of scored agent number `scored_idx` (0 = focal): focal orange-red, then a fixed cycle.
Rgb agent_color(int scored_idx);

// Colour of a predicted point at fraction `t` (0 = now, 1 = horizon) of the horizon for an agent
// whose colour is `base`: dark at the start, lighter towards the horizon (paper Fig. 2 gradient).
Rgb prediction_color(Rgb base, double t);

void set_source(cairo_t* cr, Rgb color, double alpha = 1.0);

// Fixed colours of the scene.
inline constexpr Rgb kBackground = rgb_hex(0xf6f6f3);
inline constexpr Rgb kDrivableArea = rgb_hex(0xc8ccd2);
inline constexpr Rgb kLaneWhite = rgb_hex(0xffffff);
inline constexpr Rgb kLaneYellow = rgb_hex(0xe6b400);
inline constexpr Rgb kLaneBlue = rgb_hex(0x3a7bd5);
inline constexpr Rgb kLaneUnmarked = rgb_hex(0xb3b8bf);
inline constexpr Rgb kCenterline = rgb_hex(0x8d96a3);
inline constexpr Rgb kCrossing = rgb_hex(0xf2f2f2);
inline constexpr Rgb kOtherAgent = rgb_hex(0x5f6b7a);
inline constexpr Rgb kStaticAgent = rgb_hex(0x9aa3ad);
inline constexpr Rgb kGroundTruth = rgb_hex(0x000000);
inline constexpr Rgb kText = rgb_hex(0x1f2328);
inline constexpr Rgb kBestWorld = rgb_hex(0x2b8a3e);
inline constexpr Rgb kFocal = rgb_hex(0xe8590c);

}  // namespace jp::render
