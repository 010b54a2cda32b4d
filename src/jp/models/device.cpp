#include "jp/models/device.h"

#include <dlfcn.h>
#include <torch/cuda.h>

#include <charconv>
#include <fstream>
#include <limits>

namespace jp::models {

Expected<torch::Device> parse_device_name(const std::string& text) {
  if (text == "cpu") return torch::Device(torch::kCPU);
  int index = -1;
  bool syntax = text == "cuda";
  if (!syntax && text.rfind("cuda:", 0) == 0 && text.size() > 5) {
    const char* first = text.data() + 5;
    const char* last = text.data() + text.size();
    const auto [end, ec] = std::from_chars(first, last, index);
    syntax = ec == std::errc() && end == last && index >= 0 &&
             index <= std::numeric_limits<c10::DeviceIndex>::max();
  }
  if (!syntax) return Error("device '" + text + "': not a device (cpu, cuda or cuda:N)");
  return index < 0 ? torch::Device(torch::kCUDA)
                   : torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(index));
}

Expected<torch::Device> parse_device(const std::string& text) {
  JP_ASSIGN_OR_RETURN(const torch::Device device, parse_device_name(text));
  if (device.is_cpu()) return device;
  const int index = device.has_index() ? device.index() : -1;
  if (!torch::cuda::is_available()) {
    return Error("device '" + text + "': CUDA is not available (this LibTorch has no CUDA, or no "
                 "GPU is visible)");
  }
  const auto count = static_cast<int>(torch::cuda::device_count());
  if (index >= count) {
    return Error("device '" + text + "': there are " + std::to_string(count) + " GPUs (cuda:0.." +
                 std::to_string(count - 1) + ")");
  }
  return device;
}

namespace {

std::string cpu_model_name() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  for (std::string line; std::getline(cpuinfo, line);) {
    if (line.rfind("model name", 0) != 0) continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos) break;
    const auto begin = line.find_first_not_of(' ', colon + 1);
    return begin == std::string::npos ? "CPU" : line.substr(begin);
  }
  return "CPU";
}

// The GPU's name from the CUDA driver (libcuda, present wherever a GPU is usable), looked up at
// run time so that no build needs the CUDA headers for it.
std::string gpu_name(int index) {
  void* driver = ::dlopen("libcuda.so.1", RTLD_NOW | RTLD_LOCAL);
  std::string name;
  if (driver != nullptr) {
    using Init = int (*)(unsigned);
    using Get = int (*)(int*, int);
    using Name = int (*)(char*, int, int);
    auto init = reinterpret_cast<Init>(::dlsym(driver, "cuInit"));
    auto get = reinterpret_cast<Get>(::dlsym(driver, "cuDeviceGet"));
    auto get_name = reinterpret_cast<Name>(::dlsym(driver, "cuDeviceGetName"));
    int device = 0;
    char text[256] = {};
    if (init != nullptr && get != nullptr && get_name != nullptr && init(0) == 0 &&
        get(&device, index) == 0 && get_name(text, sizeof(text) - 1, device) == 0) {
      name = text;
    }
    ::dlclose(driver);
  }
  return (name.empty() ? std::string("CUDA GPU") : name) + " (cuda:" + std::to_string(index) + ")";
}

}  // namespace

std::string device_name(const torch::Device& device) {
  if (device.is_cuda()) return gpu_name(device.has_index() ? device.index() : 0);
  return cpu_model_name();
}

void synchronize(const torch::Device& device) {
  if (device.is_cuda()) torch::cuda::synchronize(device.has_index() ? device.index() : -1);
}

}  // namespace jp::models
