// The optimizer state of a checkpoint (serialize::AdamState) and a live torch::optim::Adam:
// training-only, so it lives with the trainer; the checkpoint record itself is serialize/'s.
#pragma once

#include <torch/nn/module.h>
#include <torch/optim/adam.h>

#include <filesystem>
#include <string>

#include "jp/core/status.h"
#include "jp/serialize/checkpoint.h"

namespace jp::train {

// Adam <-> AdamState. import checks the parameter count and every state tensor's shape.
serialize::AdamState export_adam_state(const torch::optim::Adam& optimizer);
Status import_adam_state(const serialize::AdamState& state, torch::optim::Adam& optimizer,
                         const std::string& source);

// Reads a reference checkpoint into `module` and `optimizer`.
Status load_reference_checkpoint(const std::filesystem::path& path, torch::nn::Module& module,
                                 torch::optim::Adam& optimizer);

}  // namespace jp::train
