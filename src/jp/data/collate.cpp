#include "jp/data/collate.h"

#include <cstring>

#include "jp/core/check.h"
#include "jp/scene/feature_layout.h"

namespace jp::data {

namespace {

using TensorField = torch::Tensor SceneTensors::*;

// Concatenates scene.*field along dim 0 into one fresh tensor; all share trailing sizes. With
// `future`, a scene whose dim 1 is empty (a test-split scene: no future steps) gets zero rows of
// the others' length, i.e. no valid future step (pad_fut = 0).
torch::Tensor concat_rows(std::span<const SceneTensors> scenes, TensorField field,
                          bool future = false) {
  JP_CHECK(!scenes.empty(), "collate: empty batch");
  const torch::Tensor* model = &(scenes[0].*field);
  if (future) {
    for (const SceneTensors& scene : scenes) {
      if ((scene.*field).dim() >= 2 && (scene.*field).size(1) > 0) model = &(scene.*field);
    }
  }
  const torch::Tensor& first = *model;
  std::vector<int64_t> sizes = first.sizes().vec();
  int64_t rows = 0;
  for (const SceneTensors& scene : scenes) {
    const torch::Tensor& t = scene.*field;
    const bool empty_future = future && t.dim() >= 2 && t.size(1) == 0;
    JP_CHECK(t.dim() == first.dim() && t.scalar_type() == first.scalar_type() &&
                 (empty_future || t.sizes().slice(1) == first.sizes().slice(1)),
             "collate: scenes disagree in trailing shape or dtype (", t.sizes(), " vs ",
             first.sizes(), ")");
    rows += t.size(0);
  }
  sizes[0] = rows;
  torch::Tensor out = torch::empty(sizes, first.options().device(torch::kCPU));
  const size_t row_bytes = sizes[0] > 0 ? out.numel() / sizes[0] * out.element_size() : 0;
  char* dst = static_cast<char*>(out.data_ptr());
  for (const SceneTensors& scene : scenes) {
    const torch::Tensor t = (scene.*field).contiguous();
    if (future && t.dim() >= 2 && t.size(1) == 0 && first.size(1) > 0) {
      const size_t bytes = static_cast<size_t>(t.size(0)) * row_bytes;
      if (bytes > 0) std::memset(dst, 0, bytes);
      dst += bytes;
      continue;
    }
    const size_t bytes = t.numel() * t.element_size();
    if (bytes > 0) std::memcpy(dst, t.data_ptr(), bytes);
    dst += bytes;
  }
  return out;
}

}  // namespace

SceneBatch collate_inputs(std::span<const SceneTensors> scenes) {
  SceneBatch batch;
  batch.actors = concat_rows(scenes, &SceneTensors::actors);
  batch.lanes = concat_rows(scenes, &SceneTensors::lanes);
  batch.rpe.reserve(scenes.size());
  batch.num_actors.reserve(scenes.size());
  batch.num_lanes.reserve(scenes.size());
  for (const SceneTensors& scene : scenes) {
    batch.rpe.push_back(scene.rpe.clone(torch::MemoryFormat::Contiguous));
    batch.num_actors.push_back(scene.num_actors());
    batch.num_lanes.push_back(scene.num_lanes());
  }
  return batch;
}

SceneTargets collate_targets(std::span<const SceneTensors> scenes) {
  SceneTargets targets;
  targets.pos_fut = concat_rows(scenes, &SceneTensors::pos_fut, /*future=*/true);
  targets.ang_fut = concat_rows(scenes, &SceneTensors::ang_fut, true);
  targets.vel_fut = concat_rows(scenes, &SceneTensors::vel_fut, true);
  targets.has_fut = concat_rows(scenes, &SceneTensors::pad_fut, true).ne(0);
  targets.train_mask = concat_rows(scenes, &SceneTensors::train_mask);
  targets.yaw_loss_mask = concat_rows(scenes, &SceneTensors::yaw_loss_mask);
  targets.actor_ctrs = concat_rows(scenes, &SceneTensors::actor_ctrs);
  targets.actor_vecs = concat_rows(scenes, &SceneTensors::actor_vecs);
  const int64_t batch_size = static_cast<int64_t>(scenes.size());
  targets.orig = torch::empty({batch_size, 2}, torch::kFloat32);
  targets.rot = torch::empty({batch_size, 2, 2}, torch::kFloat32);
  float* orig = targets.orig.data_ptr<float>();
  float* rot = targets.rot.data_ptr<float>();
  for (int64_t b = 0; b < batch_size; ++b) {
    const SceneTensors& scene = scenes[b];
    std::memcpy(orig + 2 * b, scene.orig.contiguous().data_ptr<float>(), 2 * sizeof(float));
    std::memcpy(rot + 4 * b, scene.rot.contiguous().data_ptr<float>(), 4 * sizeof(float));
    targets.num_actors.push_back(scene.num_actors());
    targets.scored_actor_indices.push_back(scene.scored_actor_indices);
    targets.scenario_ids.push_back(scene.scenario_id);
    targets.track_ids.push_back(scene.track_ids);
  }
  return targets;
}

CollatedBatch collate(std::span<const SceneTensors> scenes) {
  return {collate_inputs(scenes), collate_targets(scenes)};
}

}  // namespace jp::data
