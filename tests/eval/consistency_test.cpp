// The scene-consistency measure on hand-made worlds: two actors meet at a crossing at (0, 0),
// actor "a" coming from the west along y = 0, actor "b" from the south along x = 0.
#include "jp/eval/consistency.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace jp::eval {
namespace {

constexpr int kT = kNumFutureSteps;

// Actor a along x (from x0 at 1 m/step, waiting at `stop_x` until `resume_step` when given);
// actor b along y likewise. Steps are 0..59 of the future.
void set_path(Forecast* f, int world, int actor, double start, double speed, double stop_at,
              int resume_step) {
  const std::span<double> p = f->trajectory(world, actor);
  double s = start;
  for (int t = 0; t < kT; ++t) {
    if (t > 0) {
      const bool waiting = t < resume_step && s + speed > stop_at;
      if (!waiting) s += speed;
    }
    p[2 * t] = actor == 0 ? s : 0.0;
    p[2 * t + 1] = actor == 0 ? 0.0 : s;
  }
}

constexpr double kNoStop = 1e9;

Forecast crossing(int num_worlds) {
  Forecast f = make_forecast("scene", {"focal", "a", "b"}, num_worlds);
  for (int k = 0; k < num_worlds; ++k) set_path(&f, k, 0, 50.0, 0.0, kNoStop, 0);  // parked focal
  return f;
}

InteractionOutcome label(int outcome) {
  InteractionOutcome l;
  l.kind = "junction_order";
  l.actors = {"a", "b"};
  l.outcome = outcome;
  return l;
}

// World helpers: a first (b waits 8 m before the point until step 40), b first, both at once.
void a_first(Forecast* f, int k) {
  set_path(f, k, 1, -20.0, 1.0, kNoStop, 0);   // reaches |x| <= 3 at step 17
  set_path(f, k, 2, -20.0, 1.0, -8.0, 40);     // waits at y = -8, reaches y = -3 at step 45
}
void b_first(Forecast* f, int k) {
  set_path(f, k, 1, -20.0, 1.0, -8.0, 40);
  set_path(f, k, 2, -20.0, 1.0, kNoStop, 0);
}
void both_first(Forecast* f, int k) {
  set_path(f, k, 1, -20.0, 1.0, kNoStop, 0);
  set_path(f, k, 2, -21.0, 1.0, kNoStop, 0);   // one step behind a: within 1 s
}

TEST(PassOrder, ReadsTheOrderAtTheConflictPoint) {
  Forecast f = crossing(4);
  a_first(&f, 0);
  b_first(&f, 1);
  both_first(&f, 2);
  set_path(&f, 3, 1, -40.0, 0.0, kNoStop, 0);  // neither moves
  set_path(&f, 3, 2, -40.0, 0.0, kNoStop, 0);
  const auto order = [&](int k) {
    return pass_order(f.trajectory(k, 1), f.trajectory(k, 2), 0.0, 0.0);
  };
  EXPECT_EQ(order(0), PassOrder::kFirstActorFirst);
  EXPECT_EQ(order(1), PassOrder::kSecondActorFirst);
  EXPECT_EQ(order(2), PassOrder::kContradictory);
  EXPECT_EQ(order(3), PassOrder::kNeither);
  // Swapping the actors swaps the reading.
  EXPECT_EQ(pass_order(f.trajectory(0, 2), f.trajectory(0, 1), 0.0, 0.0), PassOrder::kSecondActorFirst);
}

TEST(PassOrder, SeparationAndRadiusAreTheOptions) {
  Forecast f = crossing(1);
  set_path(&f, 0, 1, -20.0, 1.0, kNoStop, 0);   // a reaches at step 17
  set_path(&f, 0, 2, -29.0, 1.0, kNoStop, 0);   // b at step 26: 9 steps later
  EXPECT_EQ(pass_order(f.trajectory(0, 1), f.trajectory(0, 2), 0, 0), PassOrder::kContradictory);
  ConsistencyOptions shorter;
  shorter.min_separation_steps = 9;
  EXPECT_EQ(pass_order(f.trajectory(0, 1), f.trajectory(0, 2), 0, 0, shorter), PassOrder::kFirstActorFirst);
  // A trajectory passing 4 m beside the point does not reach it at 3 m, does at 5 m.
  Forecast g = crossing(1);
  set_path(&g, 0, 1, -20.0, 1.0, kNoStop, 0);
  for (int t = 0; t < kT; ++t) g.trajectory(0, 1)[2 * t + 1] = 4.0;
  set_path(&g, 0, 2, -40.0, 0.0, kNoStop, 0);
  EXPECT_EQ(pass_order(g.trajectory(0, 1), g.trajectory(0, 2), 0, 0), PassOrder::kNeither);
  ConsistencyOptions wider;
  wider.reach_radius_m = 5.0;
  EXPECT_EQ(pass_order(g.trajectory(0, 1), g.trajectory(0, 2), 0, 0, wider), PassOrder::kFirstActorFirst);
}

TEST(Consistency, ScenarioAndAggregate) {
  // Scene 1: worlds a-first, b-first, both, both; truth a first; best world 0.
  Forecast f = crossing(4);
  a_first(&f, 0);
  b_first(&f, 1);
  both_first(&f, 2);
  both_first(&f, 3);
  auto s1 = evaluate_consistency(f, label(0), 0);
  ASSERT_TRUE(s1) << s1.error();
  EXPECT_EQ(s1->num_contradictory, 2);
  EXPECT_TRUE(s1->best_world_true);
  EXPECT_TRUE(s1->true_outcome_covered);
  EXPECT_TRUE(s1->both_outcomes_covered);
  // The same worlds with truth b first and best world 0: wrong best world, still covered.
  auto s2 = evaluate_consistency(f, label(1), 0);
  ASSERT_TRUE(s2);
  EXPECT_FALSE(s2->best_world_true);
  EXPECT_TRUE(s2->true_outcome_covered);
  // Scene 3: every world a-first (a marginal model that always lets a go), truth b first.
  Forecast g = crossing(2);
  a_first(&g, 0);
  a_first(&g, 1);
  auto s3 = evaluate_consistency(g, label(1), 1);
  ASSERT_TRUE(s3);
  EXPECT_EQ(s3->num_contradictory, 0);
  EXPECT_FALSE(s3->true_outcome_covered);
  EXPECT_FALSE(s3->both_outcomes_covered);

  ConsistencyAccumulator acc;
  acc.add(*s1);
  acc.add(*s2);
  acc.add(*s3);
  const AggregateConsistency m = acc.result();
  EXPECT_EQ(m.num_scenarios, 3);
  EXPECT_EQ(m.num_worlds, 10);
  EXPECT_DOUBLE_EQ(m.contradictory_world_share, 4.0 / 10.0);
  EXPECT_DOUBLE_EQ(m.best_world_true_rate, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.true_outcome_coverage, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.both_outcomes_share, 2.0 / 3.0);
  EXPECT_EQ(ConsistencyAccumulator().result().num_scenarios, 0);
}

TEST(Consistency, BadLabelsAreErrors) {
  Forecast f = crossing(2);
  InteractionOutcome l = label(0);
  l.actors[1] = "nobody";
  auto missing = evaluate_consistency(f, l, 0);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("nobody"), std::string::npos);
  EXPECT_FALSE(evaluate_consistency(f, label(2), 0));
  EXPECT_FALSE(evaluate_consistency(f, label(0), 2));
  EXPECT_FALSE(evaluate_consistency(f, label(0), -1));
}

// world_spread: the mean over actors of the mean pairwise distance of the worlds' end points.
TEST(WorldSpread, MeanPairwiseFinalDistanceOverActors) {
  Forecast f = make_forecast("scene", {"focal", "a"}, 3);
  const int last = kT - 1;
  // focal: end points (0, 0), (3, 4), (6, 8): pairs 5, 10, 5 -> mean 20/3; actor a: all at (1, 1).
  for (int k = 0; k < 3; ++k) {
    f.trajectory(k, 0)[2 * last] = 3.0 * k;
    f.trajectory(k, 0)[2 * last + 1] = 4.0 * k;
    f.trajectory(k, 1)[2 * last] = 1.0;
    f.trajectory(k, 1)[2 * last + 1] = 1.0;
    f.trajectory(k, 1)[0] = 50.0 * k;  // earlier steps do not count
  }
  EXPECT_NEAR(world_spread(f), (20.0 / 3.0 + 0.0) / 2.0, 1e-12);
  // One world, or no actor: 0.
  EXPECT_EQ(world_spread(make_forecast("one", {"focal"}, 1)), 0.0);
  EXPECT_EQ(world_spread(make_forecast("none", {}, 6)), 0.0);
  // Identical worlds (a collapsed generative model): 0.
  Forecast same = crossing(4);
  EXPECT_EQ(world_spread(same), 0.0);
}

// The example scene: labelled before unlabelled, then the widest worlds, the first on ties.
TEST(WorldSpread, MostSpreadForecastPrefersLabelledScenes) {
  const auto with_spread = [](const std::string& id, double dx) {
    Forecast f = make_forecast(id, {"focal"}, 2);
    f.trajectory(1, 0)[2 * (kT - 1)] = dx;
    return f;
  };
  std::vector<Forecast> forecasts = {with_spread("wide", 9.0), with_spread("a", 2.0),
                                     with_spread("b", 3.0), with_spread("c", 3.0)};
  std::map<std::string, InteractionOutcome> labels = {{"a", label(0)}, {"b", label(0)},
                                                      {"c", label(1)}};
  EXPECT_EQ(most_spread_forecast(forecasts, labels)->scenario_id, "b");
  EXPECT_EQ(most_spread_forecast(forecasts, {})->scenario_id, "wide");
  EXPECT_EQ(most_spread_forecast({}, labels), nullptr);
}

}  // namespace
}  // namespace jp::eval
