#include "jp/data/scene_batch.h"

namespace jp::data {

SceneBatch SceneBatch::to(const torch::Device& device) const {
  SceneBatch out;
  out.actors = actors.defined() ? actors.to(device) : actors;
  out.lanes = lanes.defined() ? lanes.to(device) : lanes;
  out.rpe.reserve(rpe.size());
  for (const auto& scene_rpe : rpe) out.rpe.push_back(scene_rpe.to(device));
  out.num_actors = num_actors;
  out.num_lanes = num_lanes;
  return out;
}

}  // namespace jp::data
