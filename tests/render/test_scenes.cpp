#include "test_scenes.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace jp::testing {

synth::GeneratedScenario synthetic_scene(int64_t index) {
  synth::GeneratorConfig config;
  config.seed = 7;
  return synth::ScenarioGenerator(config).generate(index);
}

eval::Forecast constant_velocity_forecast(const av2::Scenario& scenario, int num_worlds) {
  std::vector<std::string> ids;
  for (const av2::Track* track : scenario.scored_tracks()) ids.push_back(track->track_id);
  eval::Forecast forecast = eval::make_forecast(scenario.scenario_id, ids, num_worlds);
  double total = 0.0;
  for (int k = 0; k < num_worlds; ++k) {
    forecast.probs[static_cast<size_t>(k)] = 1.0 / (k + 1);
    total += 1.0 / (k + 1);
  }
  for (double& p : forecast.probs) p /= total;
  for (int k = 0; k < num_worlds; ++k) {
    const double speed_factor = 1.0 + 0.25 * ((k + 1) / 2) * (k % 2 == 0 ? 1.0 : -1.0);
    const double turn_rad = 0.04 * ((k + 1) / 2) * (k % 2 == 0 ? -1.0 : 1.0);
    for (int a = 0; a < forecast.num_actors(); ++a) {
      const av2::Track* track = scenario.find_track(ids[static_cast<size_t>(a)]);
      const av2::ObjectState* now = track->state_at(av2::kCurrentStep);
      if (now == nullptr) now = &track->states.back();
      double x = now->x_W;
      double y = now->y_W;
      double vx = now->vx_W * speed_factor;
      double vy = now->vy_W * speed_factor;
      auto traj = forecast.trajectory(k, a);
      for (int t = 0; t < forecast.num_steps; ++t) {
        const double c = std::cos(turn_rad / av2::kStepHz);
        const double s = std::sin(turn_rad / av2::kStepHz);
        const double nvx = c * vx - s * vy;
        vy = s * vx + c * vy;
        vx = nvx;
        x += vx / av2::kStepHz;
        y += vy / av2::kStepHz;
        traj[2 * t] = x;
        traj[2 * t + 1] = y;
      }
    }
  }
  return forecast;
}

std::optional<DecodedPng> decode_png(const std::filesystem::path& path) {
  cairo_surface_t* surface = cairo_image_surface_create_from_png(path.c_str());
  if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(surface);
    return std::nullopt;
  }
  // Paint onto a known ARGB32 surface so the pixel layout is fixed whatever the PNG's format.
  DecodedPng png;
  png.width = cairo_image_surface_get_width(surface);
  png.height = cairo_image_surface_get_height(surface);
  cairo_surface_t* argb = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, png.width, png.height);
  cairo_t* cr = cairo_create(argb);
  cairo_set_source_surface(cr, surface, 0, 0);
  cairo_paint(cr);
  cairo_destroy(cr);
  cairo_surface_flush(argb);
  const unsigned char* data = cairo_image_surface_get_data(argb);
  const int stride = cairo_image_surface_get_stride(argb);
  png.pixels.resize(static_cast<size_t>(png.width) * png.height);
  for (int y = 0; y < png.height; ++y) {
    for (int x = 0; x < png.width; ++x) {
      uint32_t v = 0;
      std::copy_n(data + static_cast<size_t>(y) * stride + static_cast<size_t>(x) * 4, 4,
                  reinterpret_cast<unsigned char*>(&v));
      render::Pixel p;
      p.a = static_cast<uint8_t>(v >> 24);
      const auto un = [&](uint32_t c) {
        return p.a == 0 ? uint8_t{0} : static_cast<uint8_t>((c * 255 + p.a / 2) / p.a);
      };
      p.r = un((v >> 16) & 0xff);
      p.g = un((v >> 8) & 0xff);
      p.b = un(v & 0xff);
      png.pixels[static_cast<size_t>(y) * png.width + x] = p;
    }
  }
  cairo_surface_destroy(argb);
  cairo_surface_destroy(surface);
  return png;
}

int color_distance(const render::Pixel& pixel, const render::Rgb& color) {
  const auto channel = [](uint8_t value, double c) {
    return std::abs(static_cast<int>(value) - static_cast<int>(std::lround(c * 255.0)));
  };
  return std::max({channel(pixel.r, color.r), channel(pixel.g, color.g), channel(pixel.b, color.b)});
}

}  // namespace jp::testing
