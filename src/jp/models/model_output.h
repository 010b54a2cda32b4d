// What every trajectory decoder returns: K modes per actor, in each actor's own frame.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <vector>

namespace jp::models {

// Concatenated over the scenes of a batch (rows follow SceneBatch::actors); scene(b) narrows.
struct ModelOutput {
  torch::Tensor probs;           // [sum N_a, K] f32, softmax over modes (sums to 1 per actor)
  torch::Tensor trajectories;    // [sum N_a, K, T, 2] f32, actor frame, m; step k at t0 + 0.1 s·k
  torch::Tensor velocities;      // [sum N_a, K, T, 2] f32, actor frame, dP/ds / (T·dt): m/s·59/60
                                 //   (simpl-spec §8B.3); undefined if the decoder has none
  torch::Tensor control_points;  // [sum N_a, K, P, 2] f32, actor frame, m, P = Bezier order + 1;
                                 //   undefined for decoders without a Bezier head
  // Scene-level (joint) scores: every actor's mode k forms world k. All decoders fill these
  // (docs/models.md: the mean of the scene's per-actor mode logits); the models trained with a
  // scene-level loss rank their worlds by them, the CVAE gives uniform ones (its K samples).
  torch::Tensor scene_logits;  // [B, K] f32, before the softmax
  torch::Tensor scene_probs;   // [B, K] f32, softmax of scene_logits
  torch::Tensor kl;            // [sum N_a] f32, KL(q || p) per actor summed over the latent
                               //   dims; CVAE with a posterior (training) only, else undefined
  std::vector<int64_t> num_actors;  // per scene N_a

  int64_t batch_size() const { return static_cast<int64_t>(num_actors.size()); }
  // First row of scene b.
  int64_t actor_offset(int64_t scene_idx) const;
  // The rows of scene b (views, no copy).
  ModelOutput scene(int64_t scene_idx) const;
};

// Per-scene mean of per-actor rows: rows [sum N_a, ...] -> [B, ...] (differentiable).
torch::Tensor scene_mean(const torch::Tensor& rows, const std::vector<int64_t>& num_actors);
// The scene index of every actor row: [sum N_a] i64 on `device`.
torch::Tensor scene_index_of_rows(const std::vector<int64_t>& num_actors,
                                  const torch::Device& device);
// Fills scene_logits / scene_probs from per-actor mode logits [sum N_a, K] (the pooled score).
void set_pooled_scene_scores(ModelOutput& out, const torch::Tensor& actor_logits);
// A copy whose per-actor probs are the scene probabilities (every actor ranks its modes like the
// worlds), for evaluators that read per-actor probabilities (SIMPL's, the naive assembly).
ModelOutput with_scene_probs_per_actor(const ModelOutput& out);

}  // namespace jp::models
