// The one parser of device names (`--device`, `run.device`): "cpu", "cuda" or "cuda:N". An
// unusable device (a typo, CUDA on a LibTorch without CUDA or without a visible GPU, an index past
// the GPUs there are) is an error naming the device and the cause, found before any work starts.
#pragma once

#include <torch/types.h>

#include <string>

#include "jp/core/status.h"

namespace jp::models {

Expected<torch::Device> parse_device(const std::string& text);

}  // namespace jp::models
