// Metric definitions on hand-made cases whose values follow from av2-spec.md §4 by hand.
#include "jp/eval/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace jp::eval {
namespace {

constexpr int kT = kNumFutureSteps;

// Ground truth of actor a: moving along x at 1 m per step, offset by 10 m per actor in y.
Forecast straight_line_forecast(int num_actors, int num_worlds) {
  std::vector<std::string> ids;
  for (int a = 0; a < num_actors; ++a) ids.push_back("track" + std::to_string(a));
  Forecast f = make_forecast("scenario", ids, num_worlds, kT, /*with_gt=*/true);
  for (int a = 0; a < num_actors; ++a) {
    for (int t = 0; t < kT; ++t) {
      f.gt->positions_W[(a * kT + t) * 2] = 100.0 + t;
      f.gt->positions_W[(a * kT + t) * 2 + 1] = 10.0 * a;
    }
  }
  return f;
}

// Sets actor a in world k to the ground truth shifted by (dx, dy) at every step.
void set_shifted(Forecast* f, int world, int actor, double dx, double dy) {
  const std::span<double> p = f->trajectory(world, actor);
  const std::span<const double> g = f->gt_trajectory(actor);
  for (int t = 0; t < kT; ++t) {
    p[2 * t] = g[2 * t] + dx;
    p[2 * t + 1] = g[2 * t + 1] + dy;
  }
}

TEST(DisplacementErrors, ConstantOffsetAndLinearDrift) {
  Forecast f = straight_line_forecast(1, 2);
  set_shifted(&f, 0, 0, 0.0, 1.5);  // ADE = FDE = 1.5
  // World 1 drifts: error 0.1 * t, so ADE = 0.1 * mean(0..59) = 2.95, FDE = 5.9.
  const std::span<double> p = f.trajectory(1, 0);
  for (int t = 0; t < kT; ++t) {
    p[2 * t] = 100.0 + t + 0.1 * t;
    p[2 * t + 1] = 0.0;
  }
  const Expected<ScenarioMetrics> m = evaluate_scenario(f);
  ASSERT_TRUE(m.has_value()) << m.error();
  ASSERT_TRUE(m->single.has_value());
  EXPECT_NEAR(m->single->ade[0], 1.5, 1e-12);
  EXPECT_NEAR(m->single->fde[0], 1.5, 1e-12);
  EXPECT_NEAR(m->single->ade[1], 2.95, 1e-12);
  EXPECT_NEAR(m->single->fde[1], 5.9, 1e-12);
}

TEST(SingleAgent, BestModeByFdeAndBrier) {
  Forecast f = straight_line_forecast(1, 3);
  // Mode 0: small ADE, large FDE (only the last step is off); mode 1: FDE 1.0 everywhere.
  set_shifted(&f, 0, 0, 0.0, 0.0);
  f.trajectory(0, 0)[2 * (kT - 1) + 1] += 3.0;
  set_shifted(&f, 1, 0, 1.0, 0.0);
  set_shifted(&f, 2, 0, 0.0, 4.0);
  f.probs = {0.5, 0.3, 0.2};
  const Expected<ScenarioMetrics> m = evaluate_scenario(f);
  ASSERT_TRUE(m.has_value()) << m.error();
  const SingleAgentMetrics& s = *m->single;
  EXPECT_EQ(s.best_mode, 1);
  EXPECT_DOUBLE_EQ(s.min_fde, 1.0);
  EXPECT_DOUBLE_EQ(s.min_ade, 1.0);                     // ADE of the min-FDE mode ...
  EXPECT_NEAR(s.min_ade_independent, 3.0 / kT, 1e-12);  // ... not the smallest ADE
  EXPECT_EQ(s.miss, 0.0);
  EXPECT_DOUBLE_EQ(s.brier_min_fde, 1.0 + 0.7 * 0.7);
  EXPECT_DOUBLE_EQ(s.brier_min_ade, 1.0 + 0.7 * 0.7);
}

TEST(SingleAgent, MissIsStrictlyAboveTwoMetres) {
  Forecast f = straight_line_forecast(1, 1);
  f.probs = {1.0};
  set_shifted(&f, 0, 0, 0.0, 2.0);  // FDE exactly 2.0: not a miss
  Expected<ScenarioMetrics> m = evaluate_scenario(f);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->single->min_fde, 2.0);
  EXPECT_EQ(m->single->miss, 0.0);
  EXPECT_EQ(m->multi->actor_mr, 0.0);
  set_shifted(&f, 0, 0, 0.0, std::nextafter(2.0, 3.0));
  m = evaluate_scenario(f);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->single->miss, 1.0);
  EXPECT_EQ(m->multi->actor_mr, 1.0);
}

TEST(SingleAgent, TiesPickTheFirstMode) {
  Forecast f = straight_line_forecast(1, 3);
  set_shifted(&f, 0, 0, 0.0, 3.0);
  set_shifted(&f, 1, 0, 0.0, 1.0);
  set_shifted(&f, 2, 0, 1.0, 0.0);  // same FDE as mode 1
  const Expected<ScenarioMetrics> m = evaluate_scenario(f);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->single->best_mode, 1);
}

TEST(MultiWorld, BestWorldByMeanFdeSharedByAllActors) {
  Forecast f = straight_line_forecast(2, 2);
  // World 0: actor 0 perfect, actor 1 off by 5 -> WFDE 2.5. World 1: both off by 1.5 -> 1.5.
  set_shifted(&f, 0, 0, 0.0, 0.0);
  set_shifted(&f, 0, 1, 0.0, 5.0);
  set_shifted(&f, 1, 0, 1.5, 0.0);
  set_shifted(&f, 1, 1, -1.5, 0.0);
  f.probs = {0.6, 0.4};
  const Expected<ScenarioMetrics> m = evaluate_scenario(f);
  ASSERT_TRUE(m.has_value()) << m.error();
  const MultiWorldMetrics& w = *m->multi;
  EXPECT_EQ(w.best_world, 1);
  EXPECT_DOUBLE_EQ(w.min_sfde, 1.5);
  EXPECT_DOUBLE_EQ(w.min_sade, 1.5);
  EXPECT_EQ(w.num_missed_actors, 0);  // in world 1 nobody is above 2 m
  EXPECT_DOUBLE_EQ(w.actor_mr, 0.0);
  EXPECT_DOUBLE_EQ(w.brier_min_sfde, 1.5 + 0.6 * 0.6);
  EXPECT_DOUBLE_EQ(w.world_fde[0], 2.5);
  EXPECT_EQ(w.world_misses[1 * 2 + 0], 1);  // actor 1 missed in world 0
  EXPECT_DOUBLE_EQ(w.brier_min_sfde_independent, std::min(2.5 + 0.16, 1.5 + 0.36));
  // The single-agent best mode of the focal is world 0 (perfect), not the best world.
  EXPECT_EQ(m->single->best_mode, 0);
  EXPECT_DOUBLE_EQ(m->single->min_fde, 0.0);
}

TEST(MultiWorld, CollisionsAreSameWorldSameStepAndStrict) {
  Forecast f = straight_line_forecast(3, 3);
  for (int k = 0; k < 3; ++k) {
    for (int a = 0; a < 3; ++a) set_shifted(&f, k, a, 0.0, 0.0);  // 10 m apart: no collision
  }
  // World 0: actor 1 exactly 1.0 m from actor 0 at every step: not a collision.
  set_shifted(&f, 0, 1, 0.0, -9.0);
  // World 1: actor 2 within 0.5 m of actor 1 at one step only.
  f.trajectory(1, 2)[2 * 30 + 1] = f.trajectory(1, 1)[2 * 30 + 1] + 0.5;
  // World 2: actor 2 passes where actor 0 was one step earlier: different steps, no collision.
  for (int t = 0; t < kT; ++t) {
    f.trajectory(2, 2)[2 * t] = f.trajectory(2, 0)[2 * t] - 1.0;
    f.trajectory(2, 2)[2 * t + 1] = f.trajectory(2, 0)[2 * t + 1];
  }
  const std::vector<uint8_t> c = world_collisions(f, 1.0);
  // [A, K]
  EXPECT_EQ(c, (std::vector<uint8_t>{0, 0, 0, /*actor 1*/ 0, 1, 0, /*actor 2*/ 0, 1, 0}));
  // With a 1.5 m threshold the 1.0 m pair and the lagged pair (1.0 m apart) collide.
  const std::vector<uint8_t> loose = world_collisions(f, 1.5);
  EXPECT_EQ(loose, (std::vector<uint8_t>{1, 0, 1, 1, 1, 0, 0, 1, 1}));
}

TEST(MultiWorld, ActorCollisionRateUsesTheBestWorld) {
  Forecast f = straight_line_forecast(3, 2);
  set_shifted(&f, 0, 0, 0.0, 0.0);
  set_shifted(&f, 0, 1, 0.0, 0.0);
  set_shifted(&f, 0, 2, 0.0, -9.6);  // 0.4 m from actor 1 in world 0: WFDE 3.2
  for (int a = 0; a < 3; ++a) set_shifted(&f, 1, a, 0.0, 5.0);  // world 1: no collision, WFDE 5
  const Expected<ScenarioMetrics> m = evaluate_scenario(f);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->multi->best_world, 0);
  EXPECT_EQ(m->multi->num_collided_actors, 2);
  EXPECT_DOUBLE_EQ(m->multi->actor_cr, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m->multi->actor_cr_min_over_worlds, 0.0);
}

TEST(MultiWorld, SingleActorNeverCollides) {
  Forecast f = straight_line_forecast(1, 2);
  EXPECT_EQ(world_collisions(f, 1.0), (std::vector<uint8_t>{0, 0}));
}

TEST(IncompleteGroundTruth, EvaluatedOnValidStepsAndCounted) {
  Forecast f = straight_line_forecast(3, 1);
  f.probs = {1.0};
  set_shifted(&f, 0, 0, 0.0, 0.0);
  set_shifted(&f, 0, 1, 0.0, 0.0);
  set_shifted(&f, 0, 2, 0.0, 0.0);
  // Actor 0: last 10 steps unobserved; the prediction is 3 m off on the first 50 only at step 49.
  for (int t = 50; t < kT; ++t) f.gt->valid[0 * kT + t] = 0;
  f.trajectory(0, 0)[2 * 49 + 1] += 3.0;
  // Actor 2: no valid step at all -> not evaluated.
  for (int t = 0; t < kT; ++t) f.gt->valid[2 * kT + t] = 0;
  const Expected<ScenarioMetrics> m = evaluate_scenario(f);
  ASSERT_TRUE(m.has_value()) << m.error();
  EXPECT_EQ(m->num_incomplete_actors, 2);
  EXPECT_EQ(m->num_actors_without_gt, 1);
  EXPECT_DOUBLE_EQ(m->single->min_fde, 3.0);  // at the last valid step
  EXPECT_DOUBLE_EQ(m->single->min_ade, 3.0 / 50.0);
  EXPECT_EQ(m->multi->num_actors, 2);
  EXPECT_DOUBLE_EQ(m->multi->min_sfde, 1.5);
  EXPECT_DOUBLE_EQ(m->multi->actor_mr, 0.5);

  MetricOptions strict;
  strict.require_complete_gt = true;
  const Expected<ScenarioMetrics> rejected = evaluate_scenario(f, strict);
  ASSERT_FALSE(rejected.has_value());
  EXPECT_NE(rejected.error().find("track0' has 50 of 60 ground-truth steps"), std::string::npos)
      << rejected.error();
}

TEST(IncompleteGroundTruth, FocalWithoutTruthHasNoSingleAgentMetrics) {
  Forecast f = straight_line_forecast(2, 1);
  f.probs = {1.0};
  for (int t = 0; t < kT; ++t) f.gt->valid[t] = 0;
  const Expected<ScenarioMetrics> m = evaluate_scenario(f);
  ASSERT_TRUE(m.has_value());
  EXPECT_FALSE(m->single.has_value());
  ASSERT_TRUE(m->multi.has_value());
  EXPECT_EQ(m->multi->num_actors, 1);
}

TEST(Aggregate, MeansOverScenariosAndPooledActorRates) {
  // Scenario A: 1 actor, missed. Scenario B: 3 actors, none missed.
  Forecast a = straight_line_forecast(1, 1);
  a.scenario_id = "a";
  a.probs = {1.0};
  set_shifted(&a, 0, 0, 0.0, 4.0);
  Forecast b = straight_line_forecast(3, 1);
  b.scenario_id = "b";
  b.probs = {1.0};
  for (int i = 0; i < 3; ++i) set_shifted(&b, 0, i, 1.0, 0.0);
  const std::vector<Forecast> forecasts = {a, b};
  const Expected<EvaluationResult> r = evaluate_forecasts(forecasts);
  ASSERT_TRUE(r.has_value()) << r.error();
  const AggregateMetrics& g = r->aggregate;
  EXPECT_EQ(g.num_scenarios, 2);
  EXPECT_EQ(g.num_actors, 4);
  EXPECT_DOUBLE_EQ(g.min_sfde, (4.0 + 1.0) / 2.0);
  EXPECT_DOUBLE_EQ(g.actor_mr, 1.0 / 4.0);          // pooled
  EXPECT_DOUBLE_EQ(g.actor_mr_scenario_mean, 0.5);  // (1 + 0) / 2
  EXPECT_DOUBLE_EQ(g.miss_rate, 0.5);
  EXPECT_DOUBLE_EQ(g.min_fde, 2.5);
  EXPECT_DOUBLE_EQ(g.brier_min_fde, 2.5);  // probability 1: no Brier penalty
}

TEST(Evaluate, RejectsForecastsWithoutTruthOrWithBadProbabilities) {
  Forecast f = straight_line_forecast(1, 2);
  f.gt.reset();
  Expected<ScenarioMetrics> m = evaluate_scenario(f);
  ASSERT_FALSE(m.has_value());
  EXPECT_EQ(m.error(), "scenario 'scenario': no ground truth");
  f = straight_line_forecast(1, 2);
  f.probs = {1.2, -0.2};
  m = evaluate_scenario(f);
  ASSERT_FALSE(m.has_value());
  EXPECT_NE(m.error().find("outside [0, 1]"), std::string::npos) << m.error();
  f.probs = {0.6, 0.6};
  m = evaluate_scenario(f);
  ASSERT_FALSE(m.has_value());
  EXPECT_NE(m.error().find("sum to 1.2"), std::string::npos) << m.error();
}

}  // namespace
}  // namespace jp::eval
