#include "jp/data/scene_batch.h"

namespace jp::data {

SceneBatch SceneBatch::to(const torch::Device& device) const {
  // To a GPU the copies are queued without waiting (a copy from pinned memory overlaps the
  // computation; from pageable memory it is synchronous either way).
  const bool non_blocking = device.is_cuda();
  SceneBatch out;
  out.actors = actors.defined() ? actors.to(device, non_blocking) : actors;
  out.lanes = lanes.defined() ? lanes.to(device, non_blocking) : lanes;
  out.rpe.reserve(rpe.size());
  for (const auto& scene_rpe : rpe) out.rpe.push_back(scene_rpe.to(device, non_blocking));
  out.num_actors = num_actors;
  out.num_lanes = num_lanes;
  return out;
}

}  // namespace jp::data
