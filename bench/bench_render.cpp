// Rendering time per scene (issue 7: well under 100 ms): a synthetic scene alone, the same scene
// with six predicted worlds (one panel each, metrics included), and the shared real scenes, each
// onto a 1600x1000 image (the CLI default); PNG encoding and the SVG document separately.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/render/scene_figure.h"
#include "jp/synth/generator.h"

namespace {

constexpr int kWidth = 1600;
constexpr int kHeight = 1000;

// Constant-velocity forecasts with K speed/turn variants per scored agent (a stand-in for a
// model's output with the same shape and extent).
jp::eval::Forecast variant_forecast(const jp::av2::Scenario& scenario, int num_worlds) {
  std::vector<std::string> ids;
  for (const jp::av2::Track* track : scenario.scored_tracks()) ids.push_back(track->track_id);
  jp::eval::Forecast forecast = jp::eval::make_forecast(scenario.scenario_id, ids, num_worlds);
  for (int k = 0; k < num_worlds; ++k) {
    const double speed = 0.6 + 0.15 * k;
    const double turn_rad_per_step = 0.01 * (k - num_worlds / 2);
    for (int a = 0; a < forecast.num_actors(); ++a) {
      const jp::av2::Track* track = scenario.find_track(ids[static_cast<size_t>(a)]);
      const jp::av2::ObjectState* now = track->state_at(jp::av2::kCurrentStep);
      if (now == nullptr) now = &track->states.back();
      double x = now->x_W;
      double y = now->y_W;
      double heading = std::atan2(now->vy_W, now->vx_W);
      const double v = std::hypot(now->vx_W, now->vy_W) * speed;
      auto traj = forecast.trajectory(k, a);
      for (int t = 0; t < forecast.num_steps; ++t) {
        heading += turn_rad_per_step;
        x += v * std::cos(heading) / jp::av2::kStepHz;
        y += v * std::sin(heading) / jp::av2::kStepHz;
        traj[2 * t] = x;
        traj[2 * t + 1] = y;
      }
    }
  }
  return forecast;
}

const jp::synth::GeneratedScenario& synthetic_scene() {
  static const jp::synth::GeneratedScenario scene = [] {
    jp::synth::GeneratorConfig config;
    config.seed = 2024;
    config.layouts = {jp::synth::LayoutKind::kIntersection};
    return jp::synth::ScenarioGenerator(config).generate(0);
  }();
  return scene;
}

void draw_or_fail(benchmark::State& state, const jp::av2::Scenario& scenario,
                  const jp::av2::StaticMap& map, const jp::eval::Forecast* forecast) {
  auto canvas = jp::render::Canvas::image(kWidth, kHeight);
  const auto layout = jp::render::draw_scene_figure(*canvas, scenario, map, forecast);
  if (!layout) state.SkipWithError(layout.error().c_str());
  cairo_surface_flush(cairo_get_target(canvas->cr()));
}

void BM_RenderSyntheticScene(benchmark::State& state) {
  const auto& scene = synthetic_scene();
  for (auto _ : state) draw_or_fail(state, scene.scenario, scene.map, nullptr);
}
BENCHMARK(BM_RenderSyntheticScene)->Unit(benchmark::kMillisecond);

void BM_RenderSyntheticWorlds(benchmark::State& state) {
  const auto& scene = synthetic_scene();
  const auto forecast = variant_forecast(scene.scenario, 6);
  for (auto _ : state) draw_or_fail(state, scene.scenario, scene.map, &forecast);
}
BENCHMARK(BM_RenderSyntheticWorlds)->Unit(benchmark::kMillisecond);

std::vector<jp::av2::LoadedScenario> shared_scenes() {
  std::filesystem::path root;
  if (const char* env = std::getenv("JP_SHARED_DIR")) {
    root = env;
  } else {
    root = std::filesystem::path(JP_SOURCE_DIR).parent_path() / "shared";
  }
  std::vector<jp::av2::LoadedScenario> scenes;
  const auto index = jp::av2::discover_dataset(root / "data" / "av2");
  if (!index) return scenes;
  for (const auto& files : index->scenarios) {
    if (auto loaded = jp::av2::load_scenario(files)) scenes.push_back(std::move(*loaded));
  }
  return scenes;
}

// Per scene: each iteration draws every shared scene once; time is divided by the count.
void BM_RenderRealScenes(benchmark::State& state) {
  const auto scenes = shared_scenes();
  if (scenes.empty()) {
    state.SkipWithError("shared data not found (set JP_SHARED_DIR)");
    return;
  }
  const bool worlds = state.range(0) != 0;
  std::vector<jp::eval::Forecast> forecasts;
  for (const auto& s : scenes) forecasts.push_back(variant_forecast(s.scenario, 6));
  for (auto _ : state) {
    for (size_t i = 0; i < scenes.size(); ++i) {
      draw_or_fail(state, scenes[i].scenario, scenes[i].map, worlds ? &forecasts[i] : nullptr);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(scenes.size()));
}
BENCHMARK(BM_RenderRealScenes)->Arg(0)->Arg(1)->ArgName("worlds")->Unit(benchmark::kMillisecond);

void BM_EncodePng(benchmark::State& state) {
  const auto& scene = synthetic_scene();
  auto canvas = jp::render::Canvas::image(kWidth, kHeight);
  (void)jp::render::draw_scene_figure(*canvas, scene.scenario, scene.map, nullptr);
  const auto path = std::filesystem::temp_directory_path() / "jp_bench_render.png";
  for (auto _ : state) {
    if (const auto status = canvas->write_png(path); !status) {
      state.SkipWithError(status.message().c_str());
    }
  }
  std::filesystem::remove(path);
}
BENCHMARK(BM_EncodePng)->Unit(benchmark::kMillisecond);

void BM_RenderSvgFile(benchmark::State& state) {
  const auto& scene = synthetic_scene();
  const auto path = std::filesystem::temp_directory_path() / "jp_bench_render.svg";
  for (auto _ : state) {
    const auto layout = jp::render::render_scene_figure(path, scene.scenario, scene.map, nullptr);
    if (!layout) state.SkipWithError(layout.error().c_str());
  }
  std::filesystem::remove(path);
}
BENCHMARK(BM_RenderSvgFile)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
