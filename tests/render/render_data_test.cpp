// Real AV2 scenes (../shared/data/av2): every shared scenario renders to PNG and SVG, the PNG
// has the requested size and the focal agent's colour where the transform puts it.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "jp/av2/dataset.h"
#include "jp/render/scene_figure.h"
#include "support/shared_dir.h"
#include "svg_check.h"
#include "test_scenes.h"

namespace jp::render {
namespace {

TEST(RenderRealScenes, PngAndSvgOfEverySharedScenario) {
  JP_REQUIRE_SHARED();
  const auto dirs = jp::testing::shared_scenario_dirs();
  if (dirs.empty()) GTEST_SKIP() << "no scenarios under shared/data/av2";
  const auto out = jp::testing::make_temp_dir("jp-render-real");
  for (const auto& dir : dirs) {
    SCOPED_TRACE(dir.filename().string());
    const auto index = av2::discover_dataset(dir);
    ASSERT_TRUE(index) << index.error();
    ASSERT_EQ(index->scenarios.size(), 1u);
    const auto loaded = av2::load_scenario(index->scenarios[0]);
    ASSERT_TRUE(loaded) << loaded.error();
    // A forecast makes the figure a grid of world panels, with metrics from the real futures.
    const eval::Forecast forecast = jp::testing::constant_velocity_forecast(loaded->scenario, 6);
    SceneFigureOptions options;
    options.width = 1200;
    options.height = 800;
    const auto png_path = out / (loaded->scenario.scenario_id + ".png");
    const auto layout =
        render_scene_figure(png_path, loaded->scenario, loaded->map, &forecast, options);
    ASSERT_TRUE(layout) << layout.error();
    ASSERT_EQ(layout->panels.size(), 6u);
    EXPECT_EQ(layout->metrics.has_value(), loaded->scenario.has_future());
    const auto png = jp::testing::decode_png(png_path);
    ASSERT_TRUE(png);
    EXPECT_EQ(png->width, 1200);
    EXPECT_EQ(png->height, 800);
    const av2::ObjectState* now = loaded->scenario.focal_track().state_at(av2::kCurrentStep);
    ASSERT_NE(now, nullptr);
    for (const auto& panel : layout->panels) {
      const ImagePoint p = panel.view.to_image(now->x_W, now->y_W);
      const auto pixel = png->at(static_cast<int>(p.u), static_cast<int>(p.v));
      EXPECT_LE(jp::testing::color_distance(pixel, kFocal), 12)
          << "world " << panel.world_idx << " pixel " << int(pixel.r) << "," << int(pixel.g)
          << "," << int(pixel.b);
    }

    const auto svg_path = out / (loaded->scenario.scenario_id + ".svg");
    ASSERT_TRUE(render_scene_figure(svg_path, loaded->scenario, loaded->map, nullptr, options));
    std::ifstream in(svg_path);
    std::stringstream svg;
    svg << in.rdbuf();
    EXPECT_EQ(jp::testing::xml_problem(svg.str()), "");
  }
}

}  // namespace
}  // namespace jp::render
