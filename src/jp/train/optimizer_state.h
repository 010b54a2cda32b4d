// The optimizer state of a checkpoint (serialize::AdamState) and a live torch::optim::Adam:
// training-only, so it lives with the trainer; the checkpoint record itself is serialize/'s.
#pragma once

#include <torch/nn/module.h>
#include <torch/optim/adam.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <type_traits>

#include "jp/core/status.h"
#include "jp/serialize/checkpoint.h"

namespace jp::train {

// The key of a parameter in torch::optim::Optimizer::state() (a map of type Map): a string of the
// TensorImpl address in LibTorch 1.x (c10::guts::to_string), the address itself in later versions.
template <typename Map>
typename Map::key_type optimizer_state_key(const torch::Tensor& param) {
  using Key = typename Map::key_type;
  if constexpr (std::is_same_v<Key, std::string>) {
    std::ostringstream out;
    out << param.unsafeGetTensorImpl();
    return out.str();
  } else {
    return static_cast<Key>(param.unsafeGetTensorImpl());
  }
}

// Adam <-> AdamState. import checks the parameter count and every state tensor's shape.
serialize::AdamState export_adam_state(const torch::optim::Adam& optimizer);
Status import_adam_state(const serialize::AdamState& state, torch::optim::Adam& optimizer,
                         const std::string& source);

// Reads a reference checkpoint into `module` and `optimizer`.
Status load_reference_checkpoint(const std::filesystem::path& path, torch::nn::Module& module,
                                 torch::optim::Adam& optimizer);

}  // namespace jp::train
