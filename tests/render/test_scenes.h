// Synthetic scenes and hand-made forecasts for the render tests, and PNG decoding helpers.
#pragma once

#include <cairo.h>

#include <filesystem>
#include <optional>
#include <vector>

#include "jp/eval/forecast.h"
#include "jp/render/canvas.h"
#include "jp/render/color.h"
#include "jp/synth/generator.h"

namespace jp::testing {

// Synthetic scenario `index` of seed 7 (all 110 steps).
synth::GeneratedScenario synthetic_scene(int64_t index);

// K constant-velocity variants (speed and heading perturbed) of every scored track, focal first,
// probabilities decreasing, ground truth not attached.
eval::Forecast constant_velocity_forecast(const av2::Scenario& scenario, int num_worlds);

// A decoded PNG; nullopt when the file does not decode.
struct DecodedPng {
  int width = 0;
  int height = 0;
  std::vector<render::Pixel> pixels;  // row-major, straight alpha
  render::Pixel at(int x, int y) const { return pixels[static_cast<size_t>(y) * width + x]; }
};
std::optional<DecodedPng> decode_png(const std::filesystem::path& path);

// Largest per-channel difference between a pixel and a colour (alpha ignored).
int color_distance(const render::Pixel& pixel, const render::Rgb& color);

}  // namespace jp::testing
