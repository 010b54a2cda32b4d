// Bulk host-buffer <-> tensor helpers for data/ (architecture.md §2.9): allocate once, memcpy once.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <cstring>
#include <vector>

namespace jp::data {

template <typename T>
constexpr torch::Dtype dtype_of();
template <>
constexpr torch::Dtype dtype_of<float>() {
  return torch::kFloat32;
}
template <>
constexpr torch::Dtype dtype_of<double>() {
  return torch::kFloat64;
}
template <>
constexpr torch::Dtype dtype_of<int16_t>() {
  return torch::kInt16;
}
template <>
constexpr torch::Dtype dtype_of<int64_t>() {
  return torch::kInt64;
}
template <>
constexpr torch::Dtype dtype_of<uint8_t>() {
  return torch::kUInt8;
}
template <>
constexpr torch::Dtype dtype_of<bool>() {
  return torch::kBool;
}

// A fresh CPU tensor of `sizes` holding a copy of data[0 .. prod(sizes)).
template <typename T>
torch::Tensor tensor_from(const T* data, const std::vector<int64_t>& sizes) {
  torch::Tensor out = torch::empty(sizes, torch::TensorOptions().dtype(dtype_of<T>()));
  if (out.numel() > 0) std::memcpy(out.data_ptr(), data, sizeof(T) * out.numel());
  return out;
}
template <typename T>
torch::Tensor tensor_from(const std::vector<T>& data, const std::vector<int64_t>& sizes) {
  return tensor_from(data.data(), sizes);
}

// A [n] bool tensor from 0/1 bytes.
inline torch::Tensor bool_tensor_from(const std::vector<uint8_t>& flags) {
  torch::Tensor out = torch::empty({static_cast<int64_t>(flags.size())},
                                   torch::TensorOptions().dtype(torch::kBool));
  if (!flags.empty()) std::memcpy(out.data_ptr(), flags.data(), flags.size());
  return out;
}

// Steps [t0, t1) of a row-major [n, num_steps, channels] buffer as a fresh [n, t1 - t0, channels]
// tensor.
template <typename T>
torch::Tensor steps_tensor(const T* src, int64_t n, int64_t num_steps, int64_t channels, int64_t t0,
                           int64_t t1) {
  torch::Tensor out =
      torch::empty({n, t1 - t0, channels}, torch::TensorOptions().dtype(dtype_of<T>()));
  T* dst = static_cast<T*>(out.data_ptr());
  const int64_t row = (t1 - t0) * channels;
  if (row > 0) {
    for (int64_t i = 0; i < n; ++i) {
      std::memcpy(dst + i * row, src + (i * num_steps + t0) * channels, sizeof(T) * row);
    }
  }
  return out;
}

}  // namespace jp::data
