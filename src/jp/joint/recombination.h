// Joint worlds from marginal predictions (paper Section IV-A, model (1)).
//
// recombine(): the top-K joint combinations of the scored actors' marginal modes by the joint
// confidence alpha_scene^k = prod_i alpha_i^{k_i} (paper Eq. 1), found by beam search (one actor
// per step, keeping the K best partial combinations) and identical to exhaustive enumeration.
// assemble_naive(): world k = mode k of every actor, world probabilities = the focal's.
// Choices (tie order, renormalisation, zero probabilities) are documented in docs/evaluation.md.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "jp/eval/forecast.h"

namespace jp::joint {

// Per-actor marginal modes of one scenario, in the city frame.
struct MarginalForecast {
  std::string scenario_id;
  std::vector<std::string> track_ids;     // [A] scored tracks, focal first
  int num_modes = 0;                      // M
  int num_steps = eval::kNumFutureSteps;  // T
  std::vector<double> probs;            // [A, M] mode probabilities per actor (softmax), in [0, 1]
  std::vector<double> traj_W;           // [A, M, T, 2] f64, city frame, m
  std::vector<double> scene_probs;      // [M] the model's scene-mode probabilities (joint models)
                                        //   or empty
  std::optional<eval::GroundTruth> gt;  // copied into the assembled forecast

  int num_actors() const { return static_cast<int>(track_ids.size()); }
};

// One joint combination: a marginal mode per actor and its joint confidence.
struct JointMode {
  std::vector<int> modes;  // [A] index k_i of actor i's marginal mode
  double score = 0.0;      // prod_i alpha_i^{k_i}, multiplied in actor order

  bool operator==(const JointMode&) const = default;
};

// The min(k, M^A) best combinations of `probs` ([A, M]), ordered by score descending and, on
// equal scores, by the mode vector lexicographically ascending (a deterministic total order).
// Beam search: O(A * k * M log(k * M)) time, O(A * k) memory.
std::vector<JointMode> top_k_joint_modes(std::span<const double> probs, int num_actors,
                                         int num_modes, int k);
// The same by enumerating all M^A combinations (the oracle for tests); M^A must be <= 1e7.
std::vector<JointMode> top_k_joint_modes_exhaustive(std::span<const double> probs, int num_actors,
                                                    int num_modes, int k);

// kScene: the worlds a joint model predicts directly (scene-level loss, CVAE samples).
enum class WorldAssembly { kRecombine, kNaive, kScene };
std::string_view to_string(WorldAssembly assembly);
// "recombine" | "naive" | "scene"; nullopt otherwise.
std::optional<WorldAssembly> parse_world_assembly(std::string_view text);

// Model (1): worlds = the top-K joint modes; world probabilities = their scores renormalised to
// sum to 1 over the kept worlds. Returns min(K, M^A) worlds.
eval::Forecast recombine(const MarginalForecast& marginal, int num_worlds = 6);
// World k = mode k of every actor (k < K <= M), in the model's own mode order; world
// probabilities = the focal actor's mode probabilities (renormalised only when K < M).
eval::Forecast assemble_naive(const MarginalForecast& marginal, int num_worlds = 6);
// Joint models: world k = mode k of every actor, world probabilities = the model's scene
// probabilities (renormalised only when K < M). Contract: scene_probs has M entries.
eval::Forecast assemble_scene(const MarginalForecast& marginal, int num_worlds = 6);
eval::Forecast assemble_worlds(const MarginalForecast& marginal, WorldAssembly assembly,
                               int num_worlds = 6);

}  // namespace jp::joint
