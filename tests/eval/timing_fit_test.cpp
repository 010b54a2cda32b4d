// The inference-time fit of Table II.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "jp/eval/timing_fit.h"

namespace jp::eval {
namespace {

TEST(TimingFit, RecoversAnExactLinearLaw) {
  std::vector<TimingSample> samples;
  for (int a = 2; a <= 40; a += 3) {
    for (int l = 10; l <= 200; l += 47) {
      samples.push_back({double(a), double(l), 11.0 + 0.5 * a + 0.03 * l});
    }
  }
  const auto fit = fit_timing(samples);
  ASSERT_TRUE(fit) << fit.error();
  EXPECT_NEAR(fit->g0, 11.0, 1e-9);
  EXPECT_NEAR(fit->ga, 0.5, 1e-11);
  EXPECT_NEAR(fit->gl, 0.03, 1e-12);
  EXPECT_NEAR(fit->r2, 1.0, 1e-12);
  EXPECT_EQ(fit->num_samples, static_cast<int64_t>(samples.size()));
}

TEST(TimingFit, MeanStdAndRSquaredOfNoisyData) {
  // Times independent of N: the fit explains nothing of the two-valued noise.
  const std::vector<TimingSample> samples = {
      {1, 10, 10}, {2, 30, 12}, {3, 20, 10}, {4, 40, 12}, {5, 10, 12}, {6, 30, 10}};
  const auto fit = fit_timing(samples);
  ASSERT_TRUE(fit) << fit.error();
  EXPECT_NEAR(fit->mean_ms, 11.0, 1e-12);
  EXPECT_NEAR(fit->std_ms, std::sqrt(6.0 / 5.0), 1e-12);
  EXPECT_GE(fit->r2, 0.0);
  EXPECT_LT(fit->r2, 0.5);
  // R^2 by its definition.
  double ss_res = 0, ss_tot = 0;
  for (const auto& s : samples) {
    const double r = s.ms - (fit->g0 + fit->ga * s.num_actors + fit->gl * s.num_lanes);
    ss_res += r * r;
    ss_tot += (s.ms - 11.0) * (s.ms - 11.0);
  }
  EXPECT_NEAR(fit->r2, 1.0 - ss_res / ss_tot, 1e-12);
}

TEST(TimingFit, DegenerateInputsAreErrors) {
  EXPECT_FALSE(fit_timing(std::vector<TimingSample>{{1, 2, 3}, {2, 3, 4}}));
  // Collinear: N_l = 10 N_a.
  EXPECT_FALSE(fit_timing(std::vector<TimingSample>{{1, 10, 3}, {2, 20, 4}, {3, 30, 5}}));
  EXPECT_FALSE(fit_timing(std::vector<TimingSample>{{1, 10, 3}, {1, 10, 4}, {1, 10, 5}}));
  EXPECT_FALSE(fit_timing(std::vector<TimingSample>{{1, 10, NAN}, {2, 5, 4}, {3, 30, 5}}));
}

}  // namespace
}  // namespace jp::eval
