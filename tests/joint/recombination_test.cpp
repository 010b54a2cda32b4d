// Marginal recombination (paper model (1)): the beam search equals exhaustive enumeration, and
// the assembled forecasts carry the right trajectories and probabilities.
#include "jp/joint/recombination.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "jp/eval/metrics.h"

namespace jp::joint {
namespace {

std::string describe(const std::vector<double>& probs, int num_actors, int num_modes, int k) {
  // Appended piecewise: `"literal" + std::string` trips GCC 12's false -Wrestrict.
  std::string out = "A=";
  out += std::to_string(num_actors);
  out += " M=";
  out += std::to_string(num_modes);
  out += " K=";
  out += std::to_string(k);
  out += " probs:";
  for (const double p : probs) {
    out += ' ';
    out += std::to_string(p);
  }
  return out;
}

// Random instances: continuous probabilities (ties improbable), and probabilities drawn from
// {0, 1/16, ..., 4/16} (exact products, many ties and zero modes).
TEST(TopKJointModes, BeamSearchEqualsExhaustiveEnumeration) {
  std::mt19937_64 rng(12345);
  int checked = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int num_actors = 1 + static_cast<int>(rng() % 6);
    const int num_modes = 1 + static_cast<int>(rng() % 6);
    if (std::pow(num_modes, num_actors) > 50000) continue;
    const int k = 1 + static_cast<int>(rng() % 10);
    std::vector<double> probs(static_cast<size_t>(num_actors) * num_modes);
    const int kind = trial % 3;
    for (int a = 0; a < num_actors; ++a) {
      double sum = 0.0;
      for (int m = 0; m < num_modes; ++m) {
        double& p = probs[a * num_modes + m];
        if (kind == 0) {
          p = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
        } else if (kind == 1) {
          p = static_cast<double>(rng() % 5) / 16.0;
        } else {
          p = (rng() % 3 == 0) ? 0.0 : 0.25;  // mostly exact ties, some zero modes
        }
        sum += p;
      }
      if (kind == 0) {
        for (int m = 0; m < num_modes; ++m) probs[a * num_modes + m] /= sum;
      }
    }
    const std::vector<JointMode> beam = top_k_joint_modes(probs, num_actors, num_modes, k);
    const std::vector<JointMode> exhaustive =
        top_k_joint_modes_exhaustive(probs, num_actors, num_modes, k);
    ASSERT_EQ(beam, exhaustive) << describe(probs, num_actors, num_modes, k);
    ASSERT_EQ(beam.size(), std::min<size_t>(k, std::pow(num_modes, num_actors)));
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

TEST(TopKJointModes, OrderIsScoreThenLexicographic) {
  // Two actors with identical modes: (0,1) and (1,0) tie; the lexicographically smaller first.
  const std::vector<double> probs = {0.5, 0.3, 0.2, 0.5, 0.3, 0.2};
  const std::vector<JointMode> top = top_k_joint_modes(probs, 2, 3, 4);
  ASSERT_EQ(top.size(), 4u);
  EXPECT_EQ(top[0].modes, (std::vector<int>{0, 0}));
  EXPECT_DOUBLE_EQ(top[0].score, 0.25);
  EXPECT_EQ(top[1].modes, (std::vector<int>{0, 1}));
  EXPECT_EQ(top[2].modes, (std::vector<int>{1, 0}));
  EXPECT_EQ(top[3].modes, (std::vector<int>{0, 2}));
}

TEST(TopKJointModes, ZeroProbabilityModesComeLastInLexicographicOrder) {
  // Actor 1 has one positive mode: only 2 positive combinations; the rest score 0.
  const std::vector<double> probs = {0.6, 0.4, 0.0, 1.0};
  const std::vector<JointMode> top = top_k_joint_modes(probs, 2, 2, 4);
  ASSERT_EQ(top.size(), 4u);
  EXPECT_EQ(top[0], (JointMode{{0, 1}, 0.6}));
  EXPECT_EQ(top[1], (JointMode{{1, 1}, 0.4}));
  EXPECT_EQ(top[2], (JointMode{{0, 0}, 0.0}));
  EXPECT_EQ(top[3], (JointMode{{1, 0}, 0.0}));
}

TEST(TopKJointModes, ManyActorsStayCheapAndPickTheArgmaxFirst) {
  const int num_actors = 60;
  const int num_modes = 6;
  std::mt19937_64 rng(3);
  std::vector<double> probs(num_actors * num_modes);
  for (double& p : probs) p = std::uniform_real_distribution<double>(0.05, 1.0)(rng);
  const std::vector<JointMode> top = top_k_joint_modes(probs, num_actors, num_modes, 6);
  ASSERT_EQ(top.size(), 6u);
  for (int a = 0; a < num_actors; ++a) {
    const auto begin = probs.begin() + a * num_modes;
    EXPECT_EQ(top[0].modes[a], std::max_element(begin, begin + num_modes) - begin);
  }
  for (size_t i = 1; i < top.size(); ++i) EXPECT_LE(top[i].score, top[i - 1].score);
  // The runner-up differs from the best in exactly one actor (swapping in a second-best mode).
  int differing = 0;
  for (int a = 0; a < num_actors; ++a) differing += top[1].modes[a] != top[0].modes[a];
  EXPECT_EQ(differing, 1);
}

MarginalForecast make_marginal(int num_actors, int num_modes, uint64_t seed) {
  MarginalForecast m;
  m.scenario_id = "scene";
  for (int a = 0; a < num_actors; ++a) m.track_ids.push_back(std::to_string(a));
  m.num_modes = num_modes;
  std::mt19937_64 rng(seed);
  m.probs.resize(static_cast<size_t>(num_actors) * num_modes);
  for (int a = 0; a < num_actors; ++a) {
    double sum = 0.0;
    for (int k = 0; k < num_modes; ++k) {
      sum += m.probs[a * num_modes + k] = std::uniform_real_distribution<double>(0.1, 1.0)(rng);
    }
    for (int k = 0; k < num_modes; ++k) m.probs[a * num_modes + k] /= sum;
  }
  // Trajectory of (actor a, mode k): a constant point encoding (a, k, step), easy to trace.
  m.traj_W.resize(static_cast<size_t>(num_actors) * num_modes * m.num_steps * 2);
  for (int a = 0; a < num_actors; ++a) {
    for (int k = 0; k < num_modes; ++k) {
      for (int t = 0; t < m.num_steps; ++t) {
        const size_t i = ((static_cast<size_t>(a) * num_modes + k) * m.num_steps + t) * 2;
        m.traj_W[i] = 1000.0 * a + t;
        m.traj_W[i + 1] = 10.0 * k;
      }
    }
  }
  return m;
}

TEST(Recombine, WorldsAreTheTopJointModesWithRenormalisedProbabilities) {
  const MarginalForecast m = make_marginal(4, 6, 1);
  const eval::Forecast f = recombine(m, 6);
  const std::vector<JointMode> top = top_k_joint_modes(m.probs, 4, 6, 6);
  ASSERT_EQ(f.num_worlds, 6);
  EXPECT_EQ(f.track_ids, m.track_ids);
  double score_sum = 0.0;
  for (const JointMode& j : top) score_sum += j.score;
  for (int w = 0; w < 6; ++w) {
    EXPECT_DOUBLE_EQ(f.probs[w], top[w].score / score_sum);
    for (int a = 0; a < 4; ++a) {
      const std::span<const double> p = f.trajectory(w, a);
      EXPECT_EQ(p[0], 1000.0 * a);
      EXPECT_EQ(p[1], 10.0 * top[w].modes[a]) << "world " << w << " actor " << a;
      EXPECT_EQ(p[2 * 59], 1000.0 * a + 59);
    }
  }
  EXPECT_TRUE(eval::validate(f, {}).is_ok());
}

TEST(Recombine, FewerCombinationsThanWorlds) {
  const MarginalForecast m = make_marginal(1, 3, 2);
  const eval::Forecast f = recombine(m, 6);
  EXPECT_EQ(f.num_worlds, 3);  // M^A = 3
  EXPECT_TRUE(eval::validate(f, {}).is_ok());
}

TEST(AssembleNaive, WorldKIsModeKWithTheFocalProbabilities) {
  MarginalForecast m = make_marginal(3, 6, 4);
  m.gt = eval::GroundTruth{std::vector<double>(3 * 60 * 2, 1.0), std::vector<uint8_t>(3 * 60, 1)};
  const eval::Forecast f = assemble_naive(m, 6);
  ASSERT_EQ(f.num_worlds, 6);
  for (int w = 0; w < 6; ++w) {
    EXPECT_EQ(f.probs[w], m.probs[w]);  // focal = actor 0, unchanged
    for (int a = 0; a < 3; ++a) EXPECT_EQ(f.trajectory(w, a)[1], 10.0 * w);
  }
  ASSERT_TRUE(f.gt.has_value());
  EXPECT_TRUE(eval::evaluate_scenario(f).has_value());
  // K < M: the focal's first K probabilities, renormalised.
  const eval::Forecast f3 = assemble_worlds(m, WorldAssembly::kNaive, 3);
  const double sum = m.probs[0] + m.probs[1] + m.probs[2];
  EXPECT_DOUBLE_EQ(f3.probs[2], m.probs[2] / sum);
}

TEST(AssembleScene, WorldKIsModeKWithTheSceneProbabilities) {
  MarginalForecast m = make_marginal(3, 4, 6);
  m.scene_probs = {0.1, 0.2, 0.3, 0.4};
  const eval::Forecast f = assemble_worlds(m, WorldAssembly::kScene, 4);
  ASSERT_EQ(f.num_worlds, 4);
  for (int w = 0; w < 4; ++w) {
    EXPECT_EQ(f.probs[w], m.scene_probs[w]);  // not the focal's mode probabilities
    for (int a = 0; a < 3; ++a) EXPECT_EQ(f.trajectory(w, a)[1], 10.0 * w);
  }
  const eval::Forecast f2 = assemble_scene(m, 2);
  EXPECT_DOUBLE_EQ(f2.probs[1], 0.2 / 0.3);
  m.scene_probs.clear();  // a marginal output has none
  EXPECT_THROW(assemble_scene(m, 4), ContractError);
}

TEST(WorldAssemblyNames, ParseAndPrint) {
  EXPECT_EQ(parse_world_assembly("recombine"), WorldAssembly::kRecombine);
  EXPECT_EQ(parse_world_assembly("naive"), WorldAssembly::kNaive);
  EXPECT_EQ(parse_world_assembly("scene"), WorldAssembly::kScene);
  EXPECT_EQ(to_string(WorldAssembly::kScene), "scene");
  EXPECT_FALSE(parse_world_assembly("Naive").has_value());
  EXPECT_EQ(to_string(WorldAssembly::kRecombine), "recombine");
}

TEST(Recombine, BrokenShapesAreContractErrors) {
  MarginalForecast m = make_marginal(2, 6, 5);
  m.probs.pop_back();
  EXPECT_THROW(recombine(m, 6), ContractError);
  EXPECT_THROW(assemble_naive(make_marginal(2, 3, 5), 6), ContractError);
  const std::vector<double> negative = {0.5, -0.5};
  EXPECT_THROW(top_k_joint_modes(negative, 1, 2, 1), ContractError);
}

}  // namespace
}  // namespace jp::joint
