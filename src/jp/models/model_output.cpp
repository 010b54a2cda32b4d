#include "jp/models/model_output.h"

#include <torch/torch.h>

#include "jp/core/check.h"

namespace jp::models {

int64_t ModelOutput::actor_offset(int64_t scene_idx) const {
  JP_CHECK(scene_idx >= 0 && scene_idx < batch_size(), "scene index ", scene_idx,
           " out of range for a batch of ", batch_size());
  int64_t offset = 0;
  for (int64_t b = 0; b < scene_idx; ++b) offset += num_actors[static_cast<size_t>(b)];
  return offset;
}

ModelOutput ModelOutput::scene(int64_t scene_idx) const {
  const int64_t offset = actor_offset(scene_idx);
  const int64_t count = num_actors[static_cast<size_t>(scene_idx)];
  auto rows = [&](const torch::Tensor& t) {
    return t.defined() ? t.narrow(0, offset, count) : torch::Tensor();
  };
  ModelOutput out;
  out.probs = rows(probs);
  out.trajectories = rows(trajectories);
  out.velocities = rows(velocities);
  out.control_points = rows(control_points);
  out.kl = rows(kl);
  if (scene_logits.defined()) out.scene_logits = scene_logits.narrow(0, scene_idx, 1);
  if (scene_probs.defined()) out.scene_probs = scene_probs.narrow(0, scene_idx, 1);
  out.num_actors = {count};
  return out;
}

torch::Tensor scene_index_of_rows(const std::vector<int64_t>& num_actors,
                                  const torch::Device& device) {
  std::vector<int64_t> index;
  for (size_t b = 0; b < num_actors.size(); ++b) {
    index.insert(index.end(), static_cast<size_t>(num_actors[b]), static_cast<int64_t>(b));
  }
  return torch::tensor(index, torch::kLong).to(device);
}

torch::Tensor scene_mean(const torch::Tensor& rows, const std::vector<int64_t>& num_actors) {
  const int64_t scenes = static_cast<int64_t>(num_actors.size());
  JP_CHECK(scenes >= 1, "scene_mean: no scenes");
  std::vector<int64_t> shape = rows.sizes().vec();
  shape[0] = scenes;
  auto sums = torch::zeros(shape, rows.options())
                  .index_add(0, scene_index_of_rows(num_actors, rows.device()), rows);
  auto counts = torch::tensor(num_actors, torch::kLong).to(rows.device(), rows.scalar_type());
  for (int64_t d = 1; d < rows.dim(); ++d) counts = counts.unsqueeze(-1);
  return sums / counts.clamp_min(1);
}

void set_pooled_scene_scores(ModelOutput& out, const torch::Tensor& actor_logits) {
  out.scene_logits = scene_mean(actor_logits, out.num_actors);
  out.scene_probs = out.scene_logits.softmax(1);
}

ModelOutput with_scene_probs_per_actor(const ModelOutput& out) {
  JP_CHECK(out.scene_probs.defined(), "with_scene_probs_per_actor: no scene probabilities");
  ModelOutput copy = out;
  copy.probs = out.scene_probs.index_select(
      0, scene_index_of_rows(out.num_actors, out.scene_probs.device()));
  return copy;
}

}  // namespace jp::models
