// The one parser of device names (`--device`, `run.device`): "cpu", "cuda" or "cuda:N". An
// unusable device (a typo, CUDA on a LibTorch without CUDA or without a visible GPU, an index past
// the GPUs there are) is an error naming the device and the cause, found before any work starts.
#pragma once

#include <torch/types.h>

#include <string>

#include "jp/core/status.h"

namespace jp::models {

Expected<torch::Device> parse_device(const std::string& text);
// The spelling only, without asking whether the device is there (a configuration checked on
// another machine than the one it runs on).
Expected<torch::Device> parse_device_name(const std::string& text);

// What the tables record as the device: the CPU's model name (/proc/cpuinfo) or the GPU's name
// (the CUDA driver's cuDeviceGetName), e.g. "NVIDIA H100 80GB HBM3 (cuda:0)".
std::string device_name(const torch::Device& device);

// Waits for the device's queued work (CUDA); nothing on the CPU. Timings around a forward pass
// call it before and after.
void synchronize(const torch::Device& device);

}  // namespace jp::models
