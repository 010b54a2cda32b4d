#include "jp/data/collate.h"

#include <cstring>
#include <vector>

#include "jp/core/check.h"
#include "jp/scene/feature_layout.h"
#include "jp/scene/rpe.h"

namespace jp::data {

namespace {

using TensorField = torch::Tensor SceneTensors::*;

// Concatenates scene.*field along dim 0 into one fresh tensor; all share trailing sizes. With
// `future`, a scene whose dim 1 is empty (a test-split scene: no future steps) gets zero rows of
// the others' length, i.e. no valid future step (pad_fut = 0).
torch::Tensor concat_rows(std::span<const SceneTensors> scenes, TensorField field,
                          const CollateOptions& options, bool future = false) {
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
  torch::Tensor out = torch::empty(
      sizes, first.options().device(torch::kCPU).pinned_memory(options.pin_memory));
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

// Appends the scene's [n, 2] float rows (actors, then lanes) to `out`.
void append_rows(const torch::Tensor& t, std::vector<float>* out) {
  const torch::Tensor c = t.contiguous();
  JP_CHECK(c.scalar_type() == torch::kFloat32 && (c.numel() == 0 || c.dim() == 2) &&
               (c.numel() == 0 || c.size(1) == 2),
           "collate: token centres and headings must be [n, 2] float32, got ", c.sizes());
  const float* p = c.data_ptr<float>();
  out->insert(out->end(), p, p + c.numel());
}

}  // namespace

torch::Tensor scene_rpe(const SceneTensors& scene, const CollateOptions& options) {
  const int64_t n = scene.num_tokens();
  std::vector<float> ctrs, vecs;
  ctrs.reserve(static_cast<size_t>(2 * n));
  vecs.reserve(static_cast<size_t>(2 * n));
  append_rows(scene.actor_ctrs, &ctrs);
  if (scene.num_lanes() > 0) append_rows(scene.lane_ctrs, &ctrs);
  append_rows(scene.actor_vecs, &vecs);
  if (scene.num_lanes() > 0) append_rows(scene.lane_vecs, &vecs);
  JP_CHECK(ctrs.size() == static_cast<size_t>(2 * n) && vecs.size() == ctrs.size(),
           "collate: scene ", scene.scenario_id, " has ", ctrs.size() / 2, " token centres and ",
           vecs.size() / 2, " headings for ", n, " tokens");
  torch::Tensor out = torch::empty(
      {scene::kRpeChannels, n, n},
      torch::TensorOptions().dtype(torch::kFloat32).pinned_memory(options.pin_memory));
  scene::compute_rpe(ctrs, vecs, out.data_ptr<float>());
  return out;
}

SceneBatch collate_inputs(std::span<const SceneTensors> scenes, const CollateOptions& options) {
  SceneBatch batch;
  batch.actors = concat_rows(scenes, &SceneTensors::actors, options);
  batch.lanes = concat_rows(scenes, &SceneTensors::lanes, options);
  batch.rpe.reserve(scenes.size());
  batch.num_actors.reserve(scenes.size());
  batch.num_lanes.reserve(scenes.size());
  for (const SceneTensors& scene : scenes) {
    batch.rpe.push_back(scene_rpe(scene, options));
    batch.num_actors.push_back(scene.num_actors());
    batch.num_lanes.push_back(scene.num_lanes());
  }
  return batch;
}

SceneTargets collate_targets(std::span<const SceneTensors> scenes, const CollateOptions& options) {
  SceneTargets targets;
  targets.pos_fut = concat_rows(scenes, &SceneTensors::pos_fut, options, /*future=*/true);
  targets.ang_fut = concat_rows(scenes, &SceneTensors::ang_fut, options, true);
  targets.vel_fut = concat_rows(scenes, &SceneTensors::vel_fut, options, true);
  targets.has_fut = concat_rows(scenes, &SceneTensors::pad_fut, options, true).ne(0);
  targets.train_mask = concat_rows(scenes, &SceneTensors::train_mask, options);
  targets.yaw_loss_mask = concat_rows(scenes, &SceneTensors::yaw_loss_mask, options);
  targets.actor_ctrs = concat_rows(scenes, &SceneTensors::actor_ctrs, options);
  targets.actor_vecs = concat_rows(scenes, &SceneTensors::actor_vecs, options);
  const int64_t batch_size = static_cast<int64_t>(scenes.size());
  const auto host =
      torch::TensorOptions().dtype(torch::kFloat32).pinned_memory(options.pin_memory);
  targets.orig = torch::empty({batch_size, 2}, host);
  targets.rot = torch::empty({batch_size, 2, 2}, host);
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

CollatedBatch collate(std::span<const SceneTensors> scenes, const CollateOptions& options) {
  return {collate_inputs(scenes, options), collate_targets(scenes, options)};
}

}  // namespace jp::data
