#include "jp/joint/recombination.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include "jp/core/check.h"

namespace jp::joint {

namespace {

void check_probs(std::span<const double> probs, int num_actors, int num_modes, int k) {
  JP_CHECK(num_actors >= 1 && num_modes >= 1 && k >= 1, "A = ", num_actors, ", M = ", num_modes,
           ", K = ", k);
  JP_CHECK(probs.size() == static_cast<size_t>(num_actors) * num_modes, "probs hold ", probs.size(),
           " values, expected A*M = ", num_actors * num_modes);
  for (const double p : probs) JP_CHECK(std::isfinite(p) && p >= 0.0, "mode probability ", p);
}

// min(k, M^A) without overflow.
int num_combinations_capped(int num_actors, int num_modes, int k) {
  int64_t count = 1;
  for (int a = 0; a < num_actors && count < k; ++a) count *= num_modes;
  return static_cast<int>(std::min<int64_t>(count, k));
}

// The (score desc, modes lex asc) order of top_k_joint_modes.
bool precedes(const JointMode& a, const JointMode& b) {
  if (a.score != b.score) return a.score > b.score;
  return a.modes < b.modes;
}

// A beam entry: a partial combination over actors 0..a, stored as a back-pointer.
struct Entry {
  double score = 0.0;
  int parent = 0;   // index into the previous step's beam
  int mode = 0;     // mode of the actor of this step
  int64_t key = 0;  // lexicographic key among the step's candidates: parent lex rank * M + mode
};

}  // namespace

std::vector<JointMode> top_k_joint_modes(std::span<const double> probs, int num_actors,
                                         int num_modes, int k) {
  check_probs(probs, num_actors, num_modes, k);
  const int total = num_combinations_capped(num_actors, num_modes, k);

  // Combinations with a zero-probability mode score 0 and cannot be ranked among themselves by
  // the beam's prefix scores; they are only needed when fewer than `total` combinations are
  // positive, and then come after all positive ones, in lexicographic order (below).
  int64_t num_positive = 1;
  for (int a = 0; a < num_actors; ++a) {
    int64_t positive = 0;
    for (int m = 0; m < num_modes; ++m) positive += probs[a * num_modes + m] > 0.0;
    num_positive = std::min<int64_t>(num_positive * positive, total);
  }

  std::vector<JointMode> result;
  result.reserve(total);
  if (num_positive > 0) {
    // Beam search over actors: a prefix outside the step's top `total` (by score desc, then
    // prefix lex asc) cannot start a top-`total` combination, because the same suffix appended
    // to each of the better prefixes gives a combination that is at least as good with an
    // earlier lexicographic position (products of positive numbers are monotone under
    // rounding). So the beam of width `total` is exact.
    std::vector<std::vector<Entry>> beams(num_actors);
    std::vector<int> lex_rank = {0};  // of the previous beam's entries; the root is rank 0
    std::vector<double> prev_scores = {1.0};
    std::vector<Entry> candidates;
    candidates.reserve(static_cast<size_t>(total) * num_modes);
    std::vector<int> order;
    for (int a = 0; a < num_actors; ++a) {
      candidates.clear();
      for (size_t parent = 0; parent < prev_scores.size(); ++parent) {
        for (int m = 0; m < num_modes; ++m) {
          const double p = probs[a * num_modes + m];
          if (p <= 0.0) continue;
          // The first actor's score is its probability itself (1.0 * p is exact).
          candidates.push_back(Entry{prev_scores[parent] * p, static_cast<int>(parent), m,
                                     int64_t{lex_rank[parent]} * num_modes + m});
        }
      }
      const size_t keep = std::min<size_t>(candidates.size(), static_cast<size_t>(total));
      std::partial_sort(candidates.begin(), candidates.begin() + keep, candidates.end(),
                        [](const Entry& x, const Entry& y) {
                          if (x.score != y.score) return x.score > y.score;
                          return x.key < y.key;
                        });
      candidates.resize(keep);
      // Lexicographic ranks of the kept prefixes, for the next step's keys.
      order.resize(keep);
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(),
                [&](int x, int y) { return candidates[x].key < candidates[y].key; });
      lex_rank.assign(keep, 0);
      for (size_t r = 0; r < keep; ++r) lex_rank[order[r]] = static_cast<int>(r);
      prev_scores.resize(keep);
      for (size_t i = 0; i < keep; ++i) prev_scores[i] = candidates[i].score;
      beams[a] = candidates;
    }
    for (size_t i = 0; i < beams.back().size(); ++i) {
      JointMode joint;
      joint.score = beams.back()[i].score;
      joint.modes.resize(num_actors);
      int index = static_cast<int>(i);
      for (int a = num_actors - 1; a >= 0; --a) {
        joint.modes[a] = beams[a][index].mode;
        index = beams[a][index].parent;
      }
      result.push_back(std::move(joint));
    }
  }

  // Fill with zero-score combinations in lexicographic order (odometer), skipping the positive
  // ones already taken; at most num_positive < total of them are skipped.
  if (static_cast<int>(result.size()) < total) {
    std::vector<int> modes(num_actors, 0);
    while (static_cast<int>(result.size()) < total) {
      bool has_zero = false;
      for (int a = 0; a < num_actors; ++a) has_zero |= !(probs[a * num_modes + modes[a]] > 0.0);
      if (has_zero) result.push_back(JointMode{modes, 0.0});
      int a = num_actors - 1;
      while (a >= 0 && ++modes[a] == num_modes) modes[a--] = 0;
      if (a < 0) break;  // all combinations visited
    }
  }
  return result;
}

std::vector<JointMode> top_k_joint_modes_exhaustive(std::span<const double> probs, int num_actors,
                                                    int num_modes, int k) {
  check_probs(probs, num_actors, num_modes, k);
  int64_t count = 1;
  for (int a = 0; a < num_actors; ++a) {
    count *= num_modes;
    JP_CHECK(count <= 10'000'000, "exhaustive enumeration of more than 1e7 combinations");
  }
  std::vector<JointMode> all;
  all.reserve(count);
  std::vector<int> modes(num_actors, 0);
  for (int64_t c = 0; c < count; ++c) {
    double score = 1.0;
    for (int a = 0; a < num_actors; ++a) score *= probs[a * num_modes + modes[a]];
    all.push_back(JointMode{modes, score});
    int a = num_actors - 1;
    while (a >= 0 && ++modes[a] == num_modes) modes[a--] = 0;
  }
  const size_t keep = std::min<size_t>(all.size(), static_cast<size_t>(k));
  std::partial_sort(all.begin(), all.begin() + keep, all.end(), precedes);
  all.resize(keep);
  return all;
}

std::string_view to_string(WorldAssembly assembly) {
  switch (assembly) {
    case WorldAssembly::kRecombine:
      return "recombine";
    case WorldAssembly::kNaive:
      return "naive";
    case WorldAssembly::kScene:
      return "scene";
  }
  return "?";
}

std::optional<WorldAssembly> parse_world_assembly(std::string_view text) {
  if (text == "recombine") return WorldAssembly::kRecombine;
  if (text == "naive") return WorldAssembly::kNaive;
  if (text == "scene") return WorldAssembly::kScene;
  return std::nullopt;
}

namespace {

void check_marginal(const MarginalForecast& marginal) {
  const int num_actors = marginal.num_actors();
  JP_CHECK(num_actors >= 1, "scenario ", marginal.scenario_id, ": no actors");
  JP_CHECK(marginal.num_modes >= 1 && marginal.num_steps >= 1, "M = ", marginal.num_modes,
           ", T = ", marginal.num_steps);
  JP_CHECK(marginal.probs.size() == static_cast<size_t>(num_actors) * marginal.num_modes,
           "scenario ", marginal.scenario_id, ": probs are not [A, M]");
  JP_CHECK(marginal.traj_W.size() ==
               static_cast<size_t>(num_actors) * marginal.num_modes * marginal.num_steps * 2,
           "scenario ", marginal.scenario_id, ": trajectories are not [A, M, T, 2]");
}

// A forecast whose world w takes actor a's marginal mode modes_of_world[w][a].
eval::Forecast gather(const MarginalForecast& marginal,
                      const std::vector<std::vector<int>>& modes_of_world,
                      std::vector<double> world_probs) {
  const int num_actors = marginal.num_actors();
  const int num_worlds = static_cast<int>(modes_of_world.size());
  const size_t stride = static_cast<size_t>(marginal.num_steps) * 2;
  eval::Forecast forecast;
  forecast.scenario_id = marginal.scenario_id;
  forecast.track_ids = marginal.track_ids;
  forecast.num_worlds = num_worlds;
  forecast.num_steps = marginal.num_steps;
  forecast.probs = std::move(world_probs);
  forecast.pred_W.resize(static_cast<size_t>(num_worlds) * num_actors * stride);
  for (int w = 0; w < num_worlds; ++w) {
    for (int a = 0; a < num_actors; ++a) {
      const double* src =
          marginal.traj_W.data() +
          (static_cast<size_t>(a) * marginal.num_modes + modes_of_world[w][a]) * stride;
      std::copy(src, src + stride,
                forecast.pred_W.begin() + (static_cast<size_t>(w) * num_actors + a) * stride);
    }
  }
  forecast.gt = marginal.gt;
  return forecast;
}

}  // namespace

eval::Forecast recombine(const MarginalForecast& marginal, int num_worlds) {
  check_marginal(marginal);
  const std::vector<JointMode> joint =
      top_k_joint_modes(marginal.probs, marginal.num_actors(), marginal.num_modes, num_worlds);
  double sum = 0.0;
  for (const JointMode& j : joint) sum += j.score;
  std::vector<double> world_probs;
  std::vector<std::vector<int>> modes_of_world;
  for (const JointMode& j : joint) {
    // Renormalised over the kept worlds (AV2 needs a distribution over the submitted worlds);
    // uniform if every kept score is zero (only possible with zero or underflowing inputs).
    world_probs.push_back(sum > 0.0 ? j.score / sum : 1.0 / static_cast<double>(joint.size()));
    modes_of_world.push_back(j.modes);
  }
  return gather(marginal, modes_of_world, std::move(world_probs));
}

namespace {

// World k = mode k of every actor, with the first K of `probs` (renormalised when K < M).
eval::Forecast mode_aligned_worlds(const MarginalForecast& marginal, const double* probs,
                                   int num_worlds) {
  std::vector<double> world_probs(probs, probs + num_worlds);
  if (num_worlds < marginal.num_modes) {
    double sum = 0.0;
    for (const double p : world_probs) sum += p;
    for (double& p : world_probs) p = sum > 0.0 ? p / sum : 1.0 / num_worlds;
  }
  std::vector<std::vector<int>> modes_of_world(num_worlds);
  for (int w = 0; w < num_worlds; ++w) modes_of_world[w].assign(marginal.num_actors(), w);
  return gather(marginal, modes_of_world, std::move(world_probs));
}

}  // namespace

eval::Forecast assemble_naive(const MarginalForecast& marginal, int num_worlds) {
  check_marginal(marginal);
  JP_CHECK(num_worlds >= 1 && num_worlds <= marginal.num_modes,
           "naive assembly of K = ", num_worlds, " worlds from M = ", marginal.num_modes, " modes");
  return mode_aligned_worlds(marginal, marginal.probs.data(), num_worlds);
}

eval::Forecast assemble_scene(const MarginalForecast& marginal, int num_worlds) {
  check_marginal(marginal);
  JP_CHECK(marginal.scene_probs.size() == static_cast<size_t>(marginal.num_modes),
           "scenario ", marginal.scenario_id, ": scene assembly needs the model's ",
           marginal.num_modes, " scene probabilities, got ", marginal.scene_probs.size());
  JP_CHECK(num_worlds >= 1 && num_worlds <= marginal.num_modes,
           "scene assembly of K = ", num_worlds, " worlds from M = ", marginal.num_modes, " modes");
  return mode_aligned_worlds(marginal, marginal.scene_probs.data(), num_worlds);
}

eval::Forecast assemble_worlds(const MarginalForecast& marginal, WorldAssembly assembly,
                               int num_worlds) {
  switch (assembly) {
    case WorldAssembly::kRecombine:
      return recombine(marginal, num_worlds);
    case WorldAssembly::kNaive:
      return assemble_naive(marginal, num_worlds);
    case WorldAssembly::kScene:
      return assemble_scene(marginal, num_worlds);
  }
  JP_CHECK(false, "unknown world assembly");
  return {};
}

}  // namespace jp::joint
