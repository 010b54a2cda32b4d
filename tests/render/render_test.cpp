// Scene figures of synthetic scenes: file formats, the world-to-image transform, the focal
// agent where the transform puts it, world panels and their metrics, and bad forecasts.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "jp/core/file_util.h"
#include "jp/render/scene_figure.h"
#include "support/shared_dir.h"
#include "svg_check.h"
#include "test_scenes.h"

namespace jp::render {
namespace {

using jp::testing::color_distance;
using jp::testing::decode_png;

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(WorldChoice, ParsesAllBestAndNumbers) {
  EXPECT_EQ(WorldChoice::parse("all")->kind, WorldChoice::Kind::kAll);
  EXPECT_EQ(WorldChoice::parse("best")->kind, WorldChoice::Kind::kBest);
  const auto third = WorldChoice::parse("3");
  ASSERT_TRUE(third);
  EXPECT_EQ(third->kind, WorldChoice::Kind::kIndex);
  EXPECT_EQ(third->index, 2);
  EXPECT_FALSE(WorldChoice::parse("0"));
  EXPECT_FALSE(WorldChoice::parse("-1"));
  EXPECT_FALSE(WorldChoice::parse("2x"));
  EXPECT_FALSE(WorldChoice::parse(""));
}

TEST(Canvas, FormatFromExtension) {
  EXPECT_EQ(*format_for_path("a/b.png"), CanvasFormat::kPng);
  EXPECT_EQ(*format_for_path("FIG.SVG"), CanvasFormat::kSvg);
  const auto bad = format_for_path("fig.jpg");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("fig.jpg"), std::string::npos);
  EXPECT_FALSE(Canvas::image(0, 10));
  EXPECT_FALSE(Canvas::image(10, Canvas::kMaxSide + 1));
}

TEST(Canvas, DrawnPixelReadsBack) {
  auto canvas = Canvas::image(20, 10);
  ASSERT_TRUE(canvas);
  set_source(canvas->cr(), kFocal);
  cairo_rectangle(canvas->cr(), 5, 2, 4, 4);
  cairo_fill(canvas->cr());
  EXPECT_LE(color_distance(canvas->pixel(6, 3), kFocal), 1);
  EXPECT_EQ(canvas->pixel(15, 8).a, 0);
}

TEST(Canvas, PngRoundTripsThroughAnIndependentDecoder) {
  const auto dir = jp::testing::make_temp_dir("jp-render");
  for (const bool opaque : {false, true}) {
    auto canvas = Canvas::image(37, 23);
    ASSERT_TRUE(canvas);
    if (opaque) {
      set_source(canvas->cr(), kBackground);
      cairo_paint(canvas->cr());
    }
    set_source(canvas->cr(), kFocal, 0.6);
    cairo_arc(canvas->cr(), 15.3, 11.7, 8.0, 0.0, 6.3);
    cairo_fill(canvas->cr());
    set_source(canvas->cr(), agent_color(1));
    cairo_rectangle(canvas->cr(), 25, 2, 10, 19);
    cairo_fill(canvas->cr());
    const auto path = dir / (opaque ? "opaque.png" : "alpha.png");
    ASSERT_TRUE(canvas->write_png(path));
    const auto png = decode_png(path);  // libpng through Cairo, not our encoder
    ASSERT_TRUE(png);
    ASSERT_EQ(png->width, 37);
    ASSERT_EQ(png->height, 23);
    for (int y = 0; y < 23; ++y) {
      for (int x = 0; x < 37; ++x) {
        const Pixel a = canvas->pixel(x, y);
        const Pixel b = png->at(x, y);
        ASSERT_EQ(a.a, b.a) << x << "," << y;
        if (a.a == 0) continue;
        // Straight alpha rounds twice (ours, then the decoder's premultiplication).
        EXPECT_LE(std::abs(a.r - b.r) + std::abs(a.g - b.g) + std::abs(a.b - b.b), 6)
            << x << "," << y;
      }
    }
  }
}

TEST(ViewTransform, FitsBoxCentredWithYUp) {
  const WorldBox box{100.0, 200.0, 140.0, 220.0};  // 40 m x 20 m
  const PixelRect panel{10.0, 20.0, 400.0, 400.0};
  const ViewTransform view = fit_view(box, panel);
  EXPECT_DOUBLE_EQ(view.pixels_per_m, 10.0);  // width-limited
  const ImagePoint centre = view.to_image(120.0, 210.0);
  EXPECT_DOUBLE_EQ(centre.u, 210.0);
  EXPECT_DOUBLE_EQ(centre.v, 220.0);
  const ImagePoint top_right = view.to_image(140.0, 220.0);
  EXPECT_DOUBLE_EQ(top_right.u, 410.0);
  EXPECT_DOUBLE_EQ(top_right.v, 120.0);  // north is up
  const WorldBox visible = view.visible_box(panel);
  EXPECT_DOUBLE_EQ(visible.min_x, 100.0);
  EXPECT_DOUBLE_EQ(visible.max_x, 140.0);
  EXPECT_DOUBLE_EQ(visible.min_y, 190.0);
  EXPECT_DOUBLE_EQ(visible.max_y, 230.0);
}

TEST(FocusBox, CoversScoredAgentsAndRespectsLimits) {
  const auto generated = jp::testing::synthetic_scene(0);
  const auto& scenario = generated.scenario;
  const FocusOptions options;
  const WorldBox box = focus_box(scenario, nullptr, {}, options);
  EXPECT_GE(box.width(), options.min_extent_m);
  EXPECT_LE(box.width(), options.max_extent_m);
  for (const av2::Track* track : scenario.scored_tracks()) {
    for (const auto& s : track->states) {
      if (box.width() >= options.max_extent_m || box.height() >= options.max_extent_m) break;
      EXPECT_GE(s.x_W, box.min_x);
      EXPECT_LE(s.x_W, box.max_x);
      EXPECT_GE(s.y_W, box.min_y);
      EXPECT_LE(s.y_W, box.max_y);
    }
  }
}

// The focal footprint's centre pixel, through the panel's transform.
void expect_focal_colour(const jp::testing::DecodedPng& png, const av2::Scenario& scenario,
                         const PanelLayout& panel) {
  const av2::ObjectState* now = scenario.focal_track().state_at(av2::kCurrentStep);
  ASSERT_NE(now, nullptr);
  const ImagePoint p = panel.view.to_image(now->x_W, now->y_W);
  const int u = static_cast<int>(std::floor(p.u));
  const int v = static_cast<int>(std::floor(p.v));
  ASSERT_GE(u, 0);
  ASSERT_GE(v, 0);
  ASSERT_LT(u, png.width);
  ASSERT_LT(v, png.height);
  EXPECT_LE(color_distance(png.at(u, v), kFocal), 12)
      << "pixel (" << u << ", " << v << ") = " << int(png.at(u, v).r) << "," << int(png.at(u, v).g)
      << "," << int(png.at(u, v).b);
}

TEST(SceneFigure, SyntheticScenePngHasSizeAndFocalColour) {
  const auto generated = jp::testing::synthetic_scene(1);
  const auto dir = jp::testing::make_temp_dir("jp-render");
  SceneFigureOptions options;
  options.width = 900;
  options.height = 700;
  const auto path = dir / "scene.png";
  const auto layout = render_scene_figure(path, generated.scenario, generated.map, nullptr, options);
  ASSERT_TRUE(layout) << layout.error();
  ASSERT_EQ(layout->panels.size(), 1u);
  EXPECT_EQ(layout->panels[0].world_idx, -1);
  const auto png = decode_png(path);
  ASSERT_TRUE(png);
  EXPECT_EQ(png->width, 900);
  EXPECT_EQ(png->height, 700);
  expect_focal_colour(*png, generated.scenario, layout->panels[0]);
  // Far from any agent the image is not the focal colour (the check above can fail).
  EXPECT_GT(color_distance(png->at(2, 2), kFocal), 60);
}

TEST(SceneFigure, SyntheticSceneSvgIsWellFormedXml) {
  const auto generated = jp::testing::synthetic_scene(2);
  const eval::Forecast forecast = jp::testing::constant_velocity_forecast(generated.scenario, 3);
  const auto dir = jp::testing::make_temp_dir("jp-render");
  const auto path = dir / "scene.svg";
  SceneFigureOptions options;
  options.width = 1000;
  options.height = 600;
  ASSERT_TRUE(render_scene_figure(path, generated.scenario, generated.map, &forecast, options));
  const std::string svg = read_text(path);
  ASSERT_FALSE(svg.empty());
  EXPECT_EQ(jp::testing::xml_problem(svg), "");
  EXPECT_NE(svg.find("width=\"1000"), std::string::npos);
  EXPECT_NE(svg.find("height=\"600"), std::string::npos);
  // The check itself rejects broken documents.
  EXPECT_NE(jp::testing::xml_problem(svg.substr(0, svg.size() / 2)), "");
  EXPECT_NE(jp::testing::xml_problem("<svg><g></svg></g>"), "");
}

TEST(SceneFigure, AllWorldsGivesOnePanelPerWorldWithMetrics) {
  const auto generated = jp::testing::synthetic_scene(3);
  const eval::Forecast forecast = jp::testing::constant_velocity_forecast(generated.scenario, 6);
  const auto dir = jp::testing::make_temp_dir("jp-render");
  const auto path = dir / "worlds.png";
  SceneFigureOptions options;
  options.width = 1500;
  options.height = 1000;
  const auto layout = render_scene_figure(path, generated.scenario, generated.map, &forecast, options);
  ASSERT_TRUE(layout) << layout.error();
  ASSERT_EQ(layout->panels.size(), 6u);
  // The scenario has futures, so the figure scores every world against them.
  ASSERT_TRUE(layout->metrics);
  ASSERT_TRUE(layout->metrics->multi);
  EXPECT_EQ(layout->best_world, layout->metrics->multi->best_world);
  const auto png = decode_png(path);
  ASSERT_TRUE(png);
  for (size_t k = 0; k < layout->panels.size(); ++k) {
    EXPECT_EQ(layout->panels[k].world_idx, static_cast<int>(k));
    expect_focal_colour(*png, generated.scenario, layout->panels[k]);
    for (size_t j = 0; j < k; ++j) {  // panels do not overlap
      const auto& a = layout->panels[k].rect;
      const auto& b = layout->panels[j].rect;
      const bool apart = a.x >= b.x + b.width || b.x >= a.x + a.width || a.y >= b.y + b.height ||
                         b.y >= a.y + a.height;
      EXPECT_TRUE(apart) << k << " overlaps " << j;
    }
  }
}

TEST(SceneFigure, BestAndNumberedWorldSelectOnePanel) {
  const auto generated = jp::testing::synthetic_scene(4);
  const eval::Forecast forecast = jp::testing::constant_velocity_forecast(generated.scenario, 4);
  SceneFigureOptions options;
  options.worlds = *WorldChoice::parse("best");
  auto layout = layout_scene_figure(generated.scenario, &forecast, options);
  ASSERT_TRUE(layout) << layout.error();
  ASSERT_EQ(layout->panels.size(), 1u);
  EXPECT_EQ(layout->panels[0].world_idx, layout->best_world);
  options.worlds = *WorldChoice::parse("2");
  layout = layout_scene_figure(generated.scenario, &forecast, options);
  ASSERT_TRUE(layout);
  EXPECT_EQ(layout->panels[0].world_idx, 1);
  options.worlds = *WorldChoice::parse("5");
  layout = layout_scene_figure(generated.scenario, &forecast, options);
  ASSERT_FALSE(layout);
  EXPECT_NE(layout.error().find("4 worlds"), std::string::npos) << layout.error();
}

TEST(SceneFigure, ForecastForUnknownTrackIsAnError) {
  const auto generated = jp::testing::synthetic_scene(5);
  eval::Forecast forecast = jp::testing::constant_velocity_forecast(generated.scenario, 2);
  forecast.track_ids.back() = "no-such-track";
  const auto dir = jp::testing::make_temp_dir("jp-render");
  const auto path = dir / "bad.png";
  const auto layout = render_scene_figure(path, generated.scenario, generated.map, &forecast);
  ASSERT_FALSE(layout);
  EXPECT_NE(layout.error().find("'no-such-track' is not in the scenario"), std::string::npos)
      << layout.error();
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(check_forecast_matches(generated.scenario, forecast));
}

TEST(SceneFigure, GroundTruthIsFilledFromTheScenario) {
  const auto generated = jp::testing::synthetic_scene(6);
  const eval::Forecast forecast = jp::testing::constant_velocity_forecast(generated.scenario, 2);
  ASSERT_FALSE(forecast.gt);
  const eval::Forecast scored = with_ground_truth(generated.scenario, forecast);
  ASSERT_TRUE(scored.gt);
  const av2::Track& focal = generated.scenario.focal_track();
  const av2::ObjectState* last = focal.state_at(av2::kNumTimesteps - 1);
  ASSERT_NE(last, nullptr);
  const auto gt = scored.gt_trajectory(0);
  EXPECT_DOUBLE_EQ(gt[2 * (eval::kNumFutureSteps - 1)], last->x_W);
  EXPECT_DOUBLE_EQ(gt[2 * (eval::kNumFutureSteps - 1) + 1], last->y_W);
}

TEST(SceneFigure, TestSplitSceneWithoutFutureDraws) {
  auto generated = jp::testing::synthetic_scene(7);
  synth::strip_future(generated.scenario);
  const eval::Forecast forecast = jp::testing::constant_velocity_forecast(generated.scenario, 3);
  auto canvas = Canvas::image(800, 600);
  ASSERT_TRUE(canvas);
  const auto layout = draw_scene_figure(*canvas, generated.scenario, generated.map, &forecast);
  ASSERT_TRUE(layout) << layout.error();
  EXPECT_FALSE(layout->metrics);
  EXPECT_EQ(layout->panels.size(), 3u);
  EXPECT_EQ(layout->best_world, 0);  // highest probability without ground truth
}

}  // namespace
}  // namespace jp::render
