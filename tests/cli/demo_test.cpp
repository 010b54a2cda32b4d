// The README's first command, `jointpred demo`, as a new user runs it (defaults only): its trained
// model must beat constant velocity on the demo's validation scenes on multi-world minSFDE,
// minSADE and focal minFDE, and its figure must show an interaction scene whose predicted worlds
// differ. Slow (the whole demo: about two minutes on one core), labelled `long`; .ci/run runs it.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <string>

#include "support/run_binary.h"
#include "support/shared_dir.h"

namespace {

namespace fs = std::filesystem;

// The demo's own seed and another: the recipe must beat constant velocity, not one lucky seed
// (the earlier recipe won at seed 1 and lost at seed 2, docs/models.md "The demo's recipe").
class Demo : public ::testing::TestWithParam<const char*> {};

TEST_P(Demo, TrainedModelBeatsConstantVelocity) {
  const fs::path root = jp::testing::make_temp_dir("jp-demo-learns");
  const auto r = jp::testing::run_binary(
      JP_BINARY, "demo --out " + (root / "demo-out").string() + " --seed " + GetParam());
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  // The closing lines: ratios of the recombined SIMPL to constant velocity, and the verdict.
  const std::regex ratios(
      R"(SIMPL \(recombined worlds\) / constant velocity: minSFDE ([0-9.]+)x, minSADE ([0-9.]+)x, focal minFDE ([0-9.]+)x)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, ratios)) << r.out;
  EXPECT_LT(std::stod(m[1]), 1.0) << r.out;
  EXPECT_LT(std::stod(m[2]), 1.0) << r.out;
  EXPECT_LT(std::stod(m[3]), 1.0) << r.out;
  EXPECT_NE(r.out.find("the trained model beats constant velocity on all three"), std::string::npos)
      << r.out;
  // Every line of the evaluation is there: both world assemblies and the baseline, with the
  // scene consistency of the interaction scenes.
  for (const char* name : {"SIMPL, recombined", "SIMPL, naive worlds", "constant velocity"}) {
    EXPECT_NE(r.out.find(name), std::string::npos) << name << "\n" << r.out;
  }
  EXPECT_NE(r.out.find("contradictory worlds"), std::string::npos) << r.out;
#ifdef JP_TEST_WITH_RENDER
  // The figure: an interaction scene whose worlds' end points lie apart.
  const std::regex spread(R"(worlds of interaction scenario \S+ \(\d+ scored actors; worlds' end points ([0-9.]+) m apart)");
  ASSERT_TRUE(std::regex_search(r.out, m, spread)) << r.out;
  EXPECT_GT(std::stod(m[1]), 1.0) << r.out;
  EXPECT_GT(fs::file_size(root / "demo-out" / "worlds.png"), 10000u);
  EXPECT_GT(fs::file_size(root / "demo-out" / "curves.png"), 10000u);
#endif
}

INSTANTIATE_TEST_SUITE_P(Seeds, Demo, ::testing::Values("1", "2"),
                         [](const auto& info) { return std::string("seed") + info.param; });

}  // namespace
