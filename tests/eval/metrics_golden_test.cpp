// Golden metric values: ../shared/golden/metrics/<name>_input.json read with our forecast reader,
// evaluated, and compared with <name>_expected.json (the av2 metric functions' values) to 1e-9.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "jp/core/file_util.h"
#include "jp/eval/forecast_json.h"
#include "jp/eval/metrics.h"
#include "support/shared_dir.h"

namespace jp::eval {
namespace {

constexpr double kTol = 1e-9;

nlohmann::json load_json(const std::filesystem::path& path) {
  const Expected<std::string> text = read_file_text(path);
  EXPECT_TRUE(text.has_value()) << (text ? "" : text.error());
  return text ? nlohmann::json::parse(*text) : nlohmann::json();
}

void expect_vector_near(const std::vector<double>& actual, const nlohmann::json& expected,
                        const char* what) {
  ASSERT_EQ(actual.size(), expected.size()) << what;
  for (size_t i = 0; i < actual.size(); ++i) {
    EXPECT_NEAR(actual[i], expected[i].get<double>(), kTol) << what << "[" << i << "]";
  }
}

// world_misses / world_collisions: expected [A][K] of 0/1, ours flat [A, K].
void expect_matrix_eq(const std::vector<uint8_t>& actual, const nlohmann::json& expected,
                      const char* what) {
  size_t i = 0;
  for (const auto& row : expected) {
    for (const auto& cell : row) {
      ASSERT_LT(i, actual.size()) << what;
      EXPECT_EQ(static_cast<int>(actual[i]), cell.get<int>()) << what << " flat index " << i;
      ++i;
    }
  }
  EXPECT_EQ(i, actual.size()) << what;
}

void expect_scenario(const ScenarioMetrics& m, const nlohmann::json& e) {
  SCOPED_TRACE(m.scenario_id);
  EXPECT_EQ(m.scenario_id, e["scenario_id"].get<std::string>());
  EXPECT_EQ(m.num_worlds, e["K"].get<int>());
  EXPECT_EQ(m.num_actors, e["A"].get<int>());
  EXPECT_EQ(m.num_steps, e["T"].get<int>());
  EXPECT_EQ(m.num_incomplete_actors, 0);

  ASSERT_TRUE(m.multi.has_value());
  const MultiWorldMetrics& mw = *m.multi;
  const nlohmann::json& em = e["multi_agent"];
  EXPECT_EQ(mw.best_world, em["best_world_by_fde"].get<int>());
  EXPECT_EQ(mw.best_world_by_ade, em["best_world_by_ade"].get<int>());
  EXPECT_NEAR(mw.min_sfde, em["minSFDE"].get<double>(), kTol);
  EXPECT_NEAR(mw.min_sade, em["minSADE"].get<double>(), kTol);
  EXPECT_NEAR(mw.actor_mr, em["actorMR"].get<double>(), kTol);
  EXPECT_NEAR(mw.actor_cr, em["actorCR"].get<double>(), kTol);
  EXPECT_NEAR(mw.brier_min_sfde, em["brierMinSFDE"].get<double>(), kTol);
  EXPECT_EQ(mw.num_actors, em["num_actors"].get<int>());
  EXPECT_EQ(mw.num_missed_actors, em["num_missed_actors"].get<int>());
  EXPECT_EQ(mw.num_collided_actors, em["num_collided_actors"].get<int>());
  EXPECT_NEAR(mw.min_sade_independent, em["minSADE_independent"].get<double>(), kTol);
  EXPECT_NEAR(mw.brier_min_sfde_independent, em["brierMinSFDE_independent"].get<double>(), kTol);
  EXPECT_NEAR(mw.actor_cr_min_over_worlds, em["actorCR_min_over_worlds"].get<double>(), kTol);
  expect_vector_near(mw.world_ade, em["world_ade"], "world_ade");
  expect_vector_near(mw.world_fde, em["world_fde"], "world_fde");
  expect_vector_near(mw.world_brier_fde, em["world_brier_fde"], "world_brier_fde");
  expect_matrix_eq(mw.world_misses, em["world_misses"], "world_misses");
  expect_matrix_eq(mw.world_collisions, em["world_collisions"], "world_collisions");

  ASSERT_TRUE(m.single.has_value());
  const SingleAgentMetrics& sa = *m.single;
  const nlohmann::json& es = e["single_agent_actor0"];
  EXPECT_EQ(sa.best_mode, es["best_mode_by_fde"].get<int>());
  EXPECT_NEAR(sa.min_fde, es["minFDE"].get<double>(), kTol);
  EXPECT_NEAR(sa.min_ade, es["minADE"].get<double>(), kTol);
  EXPECT_NEAR(sa.miss, es["MR"].get<double>(), kTol);
  EXPECT_NEAR(sa.brier_min_fde, es["brierMinFDE"].get<double>(), kTol);
  EXPECT_NEAR(sa.brier_min_ade, es["brierMinADE"].get<double>(), kTol);
  EXPECT_NEAR(sa.min_ade_independent, es["minADE_independent"].get<double>(), kTol);
  expect_vector_near(sa.ade, es["ade"], "ade");
  expect_vector_near(sa.fde, es["fde"], "fde");
}

void expect_aggregate(const AggregateMetrics& a, const nlohmann::json& e) {
  EXPECT_EQ(a.num_scenarios, e["num_scenarios"].get<int>());
  EXPECT_EQ(a.num_multi_scenarios, e["num_scenarios"].get<int>());
  EXPECT_EQ(a.num_single_scenarios, e["num_scenarios"].get<int>());
  EXPECT_EQ(a.num_actors, e["num_actors"].get<int>());
  const nlohmann::json& em = e["multi_agent"];
  EXPECT_NEAR(a.min_sade, em["minSADE"].get<double>(), kTol);
  EXPECT_NEAR(a.min_sfde, em["minSFDE"].get<double>(), kTol);
  EXPECT_NEAR(a.actor_mr, em["actorMR"].get<double>(), kTol);
  EXPECT_NEAR(a.actor_cr, em["actorCR"].get<double>(), kTol);
  EXPECT_NEAR(a.brier_min_sfde, em["brierMinSFDE"].get<double>(), kTol);
  EXPECT_NEAR(a.actor_mr_scenario_mean, em["actorMR_scenario_mean"].get<double>(), kTol);
  EXPECT_NEAR(a.actor_cr_scenario_mean, em["actorCR_scenario_mean"].get<double>(), kTol);
  EXPECT_NEAR(a.min_sade_independent, em["minSADE_independent"].get<double>(), kTol);
  EXPECT_NEAR(a.brier_min_sfde_independent, em["brierMinSFDE_independent"].get<double>(), kTol);
  const nlohmann::json& es = e["single_agent_actor0"];
  EXPECT_NEAR(a.min_ade, es["minADE"].get<double>(), kTol);
  EXPECT_NEAR(a.min_fde, es["minFDE"].get<double>(), kTol);
  EXPECT_NEAR(a.miss_rate, es["MR"].get<double>(), kTol);
  EXPECT_NEAR(a.brier_min_fde, es["brierMinFDE"].get<double>(), kTol);
  EXPECT_NEAR(a.brier_min_ade, es["brierMinADE"].get<double>(), kTol);
  EXPECT_NEAR(a.min_ade_independent, es["minADE_independent"].get<double>(), kTol);
}

class GoldenMetrics : public ::testing::TestWithParam<const char*> {};

TEST_P(GoldenMetrics, MatchAv2MetricFunctions) {
  JP_REQUIRE_SHARED();
  const std::filesystem::path dir = *jp::testing::shared_dir() / "golden" / "metrics";
  const std::string name = GetParam();
  ForecastReadOptions options;
  options.num_worlds = 6;
  options.require_gt = true;
  const Expected<std::vector<Forecast>> forecasts =
      read_forecasts_json(dir / (name + "_input.json"), options);
  ASSERT_TRUE(forecasts.has_value()) << forecasts.error();
  const nlohmann::json expected = load_json(dir / (name + "_expected.json"));
  EXPECT_EQ(expected["definitions"]["miss_threshold_m"].get<double>(),
            MetricOptions{}.miss_threshold_m);
  EXPECT_EQ(expected["definitions"]["collision_threshold_m"].get<double>(),
            MetricOptions{}.collision_threshold_m);

  const Expected<EvaluationResult> result = evaluate_forecasts(*forecasts);
  ASSERT_TRUE(result.has_value()) << result.error();
  ASSERT_EQ(result->scenarios.size(), expected["scenarios"].size());
  for (size_t i = 0; i < result->scenarios.size(); ++i) {
    expect_scenario(result->scenarios[i], expected["scenarios"][i]);
  }
  expect_aggregate(result->aggregate, expected["aggregate"]);
}

INSTANTIATE_TEST_SUITE_P(Files, GoldenMetrics,
                         ::testing::Values("cv_baseline_0a1e6f0a", "cv_baseline_194e339a",
                                           "naive_grouping"));

}  // namespace
}  // namespace jp::eval
