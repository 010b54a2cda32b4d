#include "jp/models/model_output.h"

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
  out.num_actors = {count};
  return out;
}

}  // namespace jp::models
