// Batching of SIMPL scenes like the reference's collate_fn (simpl-spec.md §1.10): actors and
// lane tokens of all scenes concatenated in scene order, the RPE computed per scene from its
// token centres and headings (as the reference's collate does). Each concatenated tensor is
// allocated once and filled with one memcpy per scene (architecture.md §2.9).
#pragma once

#include <span>

#include "jp/data/scene_batch.h"
#include "jp/data/scene_targets.h"
#include "jp/data/scene_tensors.h"

namespace jp::data {

struct CollatedBatch {
  SceneBatch inputs;
  SceneTargets targets;
};

struct CollateOptions {
  // Page-locked host memory (for non-blocking copies to a GPU); needs a LibTorch with CUDA.
  bool pin_memory = false;
};

// The scene's [kRpeChannels, N, N] RPE (actors then lanes), as scene::compute_rpe gives it.
torch::Tensor scene_rpe(const SceneTensors& scene, const CollateOptions& options = {});

// The model inputs (fresh tensors, never views of the inputs).
// Contract: all scenes share history steps, lane nodes and future steps.
SceneBatch collate_inputs(std::span<const SceneTensors> scenes, const CollateOptions& options = {});
// The loss/evaluation targets.
SceneTargets collate_targets(std::span<const SceneTensors> scenes,
                             const CollateOptions& options = {});
CollatedBatch collate(std::span<const SceneTensors> scenes, const CollateOptions& options = {});

}  // namespace jp::data
