// Random training targets of one scene's actors for the training benchmarks (bench_train,
// bench_joint_models): a drifting future of 60 steps, unit headings, every step valid, every actor
// trained and its yaw scored. Header-only.
#pragma once

#include <torch/torch.h>

#include "bench_device.h"
#include "jp/data/scene_targets.h"

namespace jp::bench {

inline data::SceneTargets random_targets(int64_t na) {
  data::SceneTargets t;
  t.pos_fut = torch::cumsum(torch::randn({na, 60, 2}) * 0.3 + 1.0, 1);
  t.ang_fut = torch::nn::functional::normalize(
      torch::randn({na, 60, 2}), torch::nn::functional::NormalizeFuncOptions().dim(-1));
  t.vel_fut = torch::randn({na, 60, 2});
  t.has_fut = torch::ones({na, 60}, torch::kBool);
  t.train_mask = torch::ones({na}, torch::kBool);
  t.yaw_loss_mask = torch::ones({na}, torch::kBool);
  t.num_actors = {na};
  return t.to(device());
}

}  // namespace jp::bench
