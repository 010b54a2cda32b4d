#include "jp/models/device.h"

#include <torch/cuda.h>

#include <charconv>

namespace jp::models {

Expected<torch::Device> parse_device(const std::string& text) {
  if (text == "cpu") return torch::Device(torch::kCPU);
  int index = -1;
  bool syntax = text == "cuda";
  if (!syntax && text.rfind("cuda:", 0) == 0 && text.size() > 5) {
    const char* first = text.data() + 5;
    const char* last = text.data() + text.size();
    const auto [end, ec] = std::from_chars(first, last, index);
    syntax = ec == std::errc() && end == last && index >= 0;
  }
  if (!syntax) return Error("device '" + text + "': not a device (cpu, cuda or cuda:N)");
  if (!torch::cuda::is_available()) {
    return Error("device '" + text + "': CUDA is not available (this LibTorch has no CUDA, or no "
                 "GPU is visible)");
  }
  const auto count = static_cast<int>(torch::cuda::device_count());
  if (index >= count) {
    return Error("device '" + text + "': there are " + std::to_string(count) + " GPUs (cuda:0.." +
                 std::to_string(count - 1) + ")");
  }
  return index < 0 ? torch::Device(torch::kCUDA)
                   : torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(index));
}

}  // namespace jp::models
