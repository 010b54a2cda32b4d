// Batching of SIMPL scenes like the reference's collate_fn (simpl-spec.md §1.10): actors and
// lane tokens of all scenes concatenated in scene order, RPE kept per scene. Each output tensor is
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

// The model inputs. RPE tensors are copied (owned, contiguous), never views of the inputs.
// Contract: all scenes share history steps, lane nodes and future steps.
SceneBatch collate_inputs(std::span<const SceneTensors> scenes);
// The loss/evaluation targets.
SceneTargets collate_targets(std::span<const SceneTensors> scenes);
CollatedBatch collate(std::span<const SceneTensors> scenes);

}  // namespace jp::data
