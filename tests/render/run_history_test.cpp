// metrics.jsonl parsing and the training-curve figure.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "jp/render/curve_plot.h"
#include "jp/render/run_history.h"
#include "jp/core/file_util.h"
#include "support/shared_dir.h"
#include "test_scenes.h"

namespace jp::render {
namespace {

// `epoch` as written in metrics.jsonl: counted from 1.
std::string record(int epoch, bool validated, double train_loss, bool best = false) {
  std::string line = "{\"epoch\":" + std::to_string(epoch) +
                     ",\"lr\":0.001,\"train_loss\":" + std::to_string(train_loss) +
                     ",\"train_cls\":0.5,\"train_reg\":1.5,\"train_yaw\":0.1,\"train_scenes\":64,"
                     "\"train_seconds\":12.5,\"validated\":" +
                     (validated ? "true" : "false");
  if (validated) {
    line += ",\"val_loss\":" + std::to_string(train_loss * 1.1) +
            ",\"val_cls\":0.6,\"val_reg\":1.7,\"val_yaw\":0.1,\"val_scenes\":16,"
            "\"val_minade_1\":2.1,\"val_minfde_1\":5.0,\"val_mr_1\":0.6,\"val_brier_fde_1\":5.5,"
            "\"val_minade_k\":" + std::to_string(0.5 + 1.0 / (epoch + 1)) +
            ",\"val_minfde_k\":" + std::to_string(1.0 + 2.0 / (epoch + 1)) +
            ",\"val_mr_k\":0.2,\"val_brier_fde_k\":1.9";
  }
  line += std::string(",\"best\":") + (best ? "true" : "false") + "}";
  return line;
}

TEST(RunHistory, ParsesEpochsInOrder) {
  const std::string text = record(2, true, 2.0, true) + "\n\n" + record(1, false, 3.0) + "\n";
  const auto history = parse_run_history(text, "run/metrics.jsonl");
  ASSERT_TRUE(history) << history.error();
  ASSERT_EQ(history->epochs.size(), 2u);
  EXPECT_EQ(history->epochs[0].epoch, 0);  // the file's epoch 1 (0-based in memory)
  EXPECT_FALSE(history->epochs[0].validated);
  EXPECT_DOUBLE_EQ(history->epochs[0].train_loss, 3.0);
  EXPECT_EQ(history->epochs[1].epoch, 1);
  ASSERT_TRUE(history->epochs[1].validated);
  EXPECT_NEAR(history->epochs[1].val.minfde_k, 1.0 + 2.0 / 3.0, 1e-6);
  EXPECT_EQ(history->epochs[1].val.num_scenes, 16);
  EXPECT_TRUE(history->epochs[1].best);
}

TEST(RunHistory, ARepeatedEpochKeepsTheLastRecord) {
  const std::string text = record(1, false, 3.0) + "\n" + record(1, false, 2.5) + "\n";
  const auto history = parse_run_history(text, "m.jsonl");
  ASSERT_TRUE(history);
  ASSERT_EQ(history->epochs.size(), 1u);
  EXPECT_DOUBLE_EQ(history->epochs[0].train_loss, 2.5);
}

TEST(RunHistory, NullIsAGap) {
  std::string line = record(1, true, 1.0);
  const std::string key = "\"val_loss\":";
  const size_t at = line.find(key) + key.size();
  line.replace(at, line.find(',', at) - at, "null");
  const auto history = parse_run_history(line, "m.jsonl");
  ASSERT_TRUE(history) << history.error();
  EXPECT_TRUE(std::isnan(history->epochs[0].val_loss));
}

// An ELBO run's records carry the KL terms (beta * KL); records without them (runs from before
// the ELBO, and the lines above) read as 0.
TEST(RunHistory, ReadsTheKlTerms) {
  std::string line = record(1, true, 2.0);
  line.insert(line.find(",\"train_scenes\""), ",\"train_kl\":0.25");
  line.insert(line.find(",\"val_scenes\""), ",\"val_kl\":0.375");
  const auto history = parse_run_history(line + "\n" + record(2, true, 1.5), "m.jsonl");
  ASSERT_TRUE(history) << history.error();
  ASSERT_EQ(history->epochs.size(), 2u);
  EXPECT_DOUBLE_EQ(history->epochs[0].train_kl, 0.25);
  EXPECT_DOUBLE_EQ(history->epochs[0].val_kl, 0.375);
  EXPECT_EQ(history->epochs[1].train_kl, 0.0);
  EXPECT_EQ(history->epochs[1].val_kl, 0.0);
  std::string bad = line;
  bad.replace(bad.find("\"val_kl\":0.375"), 14, "\"val_kl\":\"x\"");
  const auto error = parse_run_history(bad, "m.jsonl");
  ASSERT_FALSE(error);
  EXPECT_EQ(error.error(), "m.jsonl:1: 'val_kl' must be a number");
}

void expect_error(const std::string& text, const std::string& expected) {
  const auto history = parse_run_history(text, "m.jsonl");
  ASSERT_FALSE(history) << "accepted: " << text;
  EXPECT_EQ(history.error().rfind(expected, 0), 0u) << history.error();
}

TEST(RunHistory, MalformedLinesNameLineAndCause) {
  expect_error("", "m.jsonl: no epoch records");
  expect_error(record(1, false, 1.0) + "\n{\"epoch\": 1,", "m.jsonl:2: not valid JSON");
  expect_error("[1, 2]", "m.jsonl:1: expected a JSON object");
  std::string no_loss = record(1, false, 1.0);
  no_loss.erase(no_loss.find("\"train_loss\""), no_loss.find("\"train_cls\"") - no_loss.find("\"train_loss\""));
  expect_error(no_loss, "m.jsonl:1: missing key 'train_loss'");
  std::string text_epoch = record(1, false, 1.0);
  text_epoch.replace(text_epoch.find("\"epoch\":1"), 9, "\"epoch\":\"1\"");
  expect_error(text_epoch, "m.jsonl:1: 'epoch' must be an integer");
  expect_error(record(0, false, 1.0), "m.jsonl:1: 'epoch' must be >= 1 (epochs count from 1)");
  std::string missing_val = record(1, true, 1.0);
  missing_val.erase(missing_val.find(",\"val_mr_k\""), 14);
  expect_error(missing_val, "m.jsonl:1: missing key 'val_mr_k'");
  std::string bad_flag = record(1, false, 1.0);
  bad_flag.replace(bad_flag.find("\"validated\":false"), 17, "\"validated\":0");
  expect_error(bad_flag, "m.jsonl:1: 'validated' must be true or false");
}

TEST(RunHistory, ReadsARunFolder) {
  const auto dir = jp::testing::make_temp_dir("jp-run");
  const auto run = dir / "simpl_small";
  std::filesystem::create_directories(run);
  ASSERT_TRUE(write_file_atomic(run / "metrics.jsonl", record(1, true, 1.0) + "\n"));
  const auto history = read_run_history(run);
  ASSERT_TRUE(history) << history.error();
  EXPECT_EQ(history->name, "simpl_small");
  const auto missing = read_run_history(dir / "nope");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("nope"), std::string::npos);
}

TEST(CurvePlot, RendersSeveralRunsToPngAndSvg) {
  std::string a;
  std::string b;
  for (int epoch = 0; epoch < 12; ++epoch) {
    a += record(epoch + 1, epoch % 2 == 1, 3.0 / (epoch + 1), epoch == 11) + "\n";
    b += record(epoch + 1, epoch % 3 == 2, 2.5 / (epoch + 1) + 0.2, epoch == 8) + "\n";
  }
  auto run_a = parse_run_history(a, "a");
  auto run_b = parse_run_history(b, "b");
  ASSERT_TRUE(run_a && run_b);
  const std::vector<RunHistory> runs = {*run_a, *run_b};
  const auto dir = jp::testing::make_temp_dir("jp-curves");
  ASSERT_TRUE(render_run_curves(dir / "curves.png", runs, {1200, 800}));
  const auto png = jp::testing::decode_png(dir / "curves.png");
  ASSERT_TRUE(png);
  EXPECT_EQ(png->width, 1200);
  EXPECT_EQ(png->height, 800);
  ASSERT_TRUE(render_run_curves(dir / "curves.svg", runs));
  EXPECT_TRUE(std::filesystem::file_size(dir / "curves.svg") > 1000);
  const auto bad = render_run_curves(dir / "curves.gif", runs);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.message().find("curves.gif"), std::string::npos);
}

// Many runs: the legend wraps into further rows instead of running off the image, so every run's
// swatch is drawn (the seventh colour of the palette, #2fa8e0, in a second row).
TEST(CurvePlot, LegendWrapsWhenRunsDoNotFitOneRow) {
  std::vector<RunHistory> runs;
  for (int r = 0; r < 7; ++r) {
    std::string text;
    for (int epoch = 0; epoch < 4; ++epoch) text += record(epoch + 1, true, 2.0 / (epoch + 1)) + "\n";
    auto run = parse_run_history(text, "marginal_recombination_run_" + std::to_string(r));
    ASSERT_TRUE(run);
    runs.push_back(*run);
  }
  auto canvas = Canvas::image(1500, 900);
  ASSERT_TRUE(canvas);
  draw_run_curves(*canvas, runs);
  const auto is_seventh = [](const Pixel& p) { return p.r == 0x2f && p.g == 0xa8 && p.b == 0xe0; };
  int first_row = 0, later_rows = 0;
  for (int y = 0; y < 64; ++y) {  // the legend rows (ui = 1.125: rows of 29 px)
    for (int x = 0; x < 1500; ++x) {
      if (!is_seventh(canvas->pixel(x, y))) continue;
      (y < 36 ? first_row : later_rows) += 1;
    }
  }
  EXPECT_EQ(first_row, 0);
  EXPECT_GT(later_rows, 20);  // the swatch, a 3 px wide line
  EXPECT_TRUE(canvas->finish());
}

TEST(CurvePlot, RunWithoutValidationStillDraws) {
  const auto run = parse_run_history(record(1, false, 1.0) + "\n" + record(1, false, 0.8), "r");
  ASSERT_TRUE(run);
  auto canvas = Canvas::image(900, 600);
  ASSERT_TRUE(canvas);
  draw_run_curves(*canvas, std::span<const RunHistory>(&*run, 1));
  EXPECT_TRUE(canvas->finish());
}

}  // namespace
}  // namespace jp::render
