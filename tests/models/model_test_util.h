// Helpers shared by the model tests: random SceneBatches, tensor comparisons, golden scene files.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "jp/data/scene_batch.h"
#include "jp/models/model_output.h"
#include "jp/serialize/format/torch_archive.h"
#include "jp/serialize/tensor_value.h"

namespace jp::testing {

// Random inputs with the reference's shapes; rpe channels look like the real ones (cos/sin in
// [-1, 1], distance >= 0) but need not be consistent.
inline data::SceneBatch random_batch(const std::vector<std::pair<int64_t, int64_t>>& scenes,
                                     uint64_t seed) {
  torch::manual_seed(seed);
  data::SceneBatch batch;
  std::vector<torch::Tensor> actors;
  std::vector<torch::Tensor> lanes;
  for (const auto& [na, nl] : scenes) {
    actors.push_back(torch::randn({na, 14, 48}));
    lanes.push_back(torch::randn({nl, 10, 16}));
    const int64_t n = na + nl;
    auto rpe = torch::rand({5, n, n}) * 2 - 1;
    rpe[4] = torch::rand({n, n}) * 3;
    batch.rpe.push_back(rpe);
    batch.num_actors.push_back(na);
    batch.num_lanes.push_back(nl);
  }
  batch.actors = torch::cat(actors, 0);
  batch.lanes = torch::cat(lanes, 0);
  return batch;
}

inline double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.numel() == 0 && b.numel() == 0) return 0.0;
  return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

struct OutputDiff {
  double probs = 0, trajectories = 0, velocities = 0, control_points = 0;
  double max() const { return std::max({probs, trajectories, velocities, control_points}); }
};

inline OutputDiff diff_outputs(const models::ModelOutput& a, const models::ModelOutput& b) {
  return {max_abs_diff(a.probs, b.probs), max_abs_diff(a.trajectories, b.trajectories),
          max_abs_diff(a.velocities, b.velocities),
          max_abs_diff(a.control_points, b.control_points)};
}

// A plain {name: tensor} golden file (scenes/<id>.pt), read with our torch.save reader.
inline std::map<std::string, torch::Tensor> load_tensor_dict(const std::filesystem::path& path) {
  auto root = serialize::read_torch_archive(path);
  if (!root) throw std::runtime_error(root.error());
  std::map<std::string, torch::Tensor> out;
  for (const auto& [key, value] : (*root)->entries) {
    if (key->is(serialize::pickle::Value::Kind::kString) &&
        value->is(serialize::pickle::Value::Kind::kTensor)) {
      out[key->string_value] = serialize::to_tensor(*value);
    }
  }
  return out;
}

}  // namespace jp::testing
