// Test helper: the golden reference scenes (../shared/golden/scenes/<id>.{pt,json}) and an
// element-wise comparison of our buffers against their tensors.
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "support/shared_dir.h"

namespace jp::testing {

struct GoldenScene {
  std::map<std::string, torch::Tensor> tensors;
  nlohmann::json json;

  const torch::Tensor& at(const std::string& key) const {
    const auto it = tensors.find(key);
    if (it == tensors.end()) throw std::runtime_error("golden key missing: " + key);
    return it->second;
  }
};

inline std::optional<GoldenScene> load_golden_scene(const std::string& scenario_id) {
  const auto shared = shared_dir();
  if (!shared) return std::nullopt;
  const auto dir = *shared / "golden" / "scenes";
  std::ifstream pt(dir / (scenario_id + ".pt"), std::ios::binary);
  std::ifstream js(dir / (scenario_id + ".json"));
  if (!pt || !js) return std::nullopt;
  std::vector<char> bytes((std::istreambuf_iterator<char>(pt)), std::istreambuf_iterator<char>());
  GoldenScene golden;
  const auto dict = torch::pickle_load(bytes).toGenericDict();
  for (const auto& entry : dict) {
    if (entry.value().isTensor()) {
      golden.tensors[entry.key().toStringRef()] = entry.value().toTensor();
    }
  }
  golden.json = nlohmann::json::parse(js);
  return golden;
}

// Max |ours - golden| and the count of elements that are not bit-identical.
struct Comparison {
  double max_abs_error = 0.0;
  int64_t num_different = 0;
  int64_t num_elements = 0;
};

// Accumulates the worst error per key over several scenes (printed by the test at the end).
inline std::map<std::string, Comparison>& comparison_log() {
  static std::map<std::string, Comparison> log;
  return log;
}

template <typename T>
Comparison compare_to_golden(const std::string& key, const torch::Tensor& golden, const T* ours,
                             int64_t count, std::vector<int64_t> shape, double tolerance) {
  Comparison result;
  EXPECT_EQ(golden.sizes().vec(), shape) << key << ": shape";
  if (golden.sizes().vec() != shape) return result;
  EXPECT_EQ(golden.numel(), count) << key << ": element count";
  const torch::Tensor as_double = golden.contiguous().to(torch::kFloat64);
  const double* g = as_double.data_ptr<double>();
  int64_t first_bad = -1;
  for (int64_t i = 0; i < count; ++i) {
    const double ours_i = static_cast<double>(ours[i]);
    const bool both_nan = std::isnan(ours_i) && std::isnan(g[i]);
    const double error = both_nan ? 0.0 : std::fabs(ours_i - g[i]);
    if (!(error <= tolerance) && first_bad < 0) first_bad = i;
    if (!(error <= result.max_abs_error)) result.max_abs_error = error;
    if (!both_nan && ours_i != g[i]) ++result.num_different;
  }
  result.num_elements = count;
  EXPECT_LT(first_bad, 0) << key << ": element " << first_bad << " ours "
                          << (first_bad >= 0 ? static_cast<double>(ours[first_bad]) : 0.0)
                          << " golden " << (first_bad >= 0 ? g[first_bad] : 0.0)
                          << " (max abs error " << result.max_abs_error << ")";
  Comparison& logged = comparison_log()[key];
  logged.max_abs_error = std::max(logged.max_abs_error, result.max_abs_error);
  logged.num_different += result.num_different;
  logged.num_elements += result.num_elements;
  return result;
}

template <typename T>
Comparison compare_to_golden(const GoldenScene& golden, const std::string& key,
                             const std::vector<T>& ours, std::vector<int64_t> shape,
                             double tolerance = 1e-5) {
  return compare_to_golden(key, golden.at(key), ours.data(), static_cast<int64_t>(ours.size()),
                           std::move(shape), tolerance);
}

inline void print_comparison_log() {
  std::printf("%-24s %14s %12s %12s\n", "key", "max_abs_error", "elements", "not_bitexact");
  for (const auto& [key, c] : comparison_log()) {
    std::printf("%-24s %14.3g %12ld %12ld\n", key.c_str(), c.max_abs_error,
                static_cast<long>(c.num_elements), static_cast<long>(c.num_different));
  }
}

}  // namespace jp::testing
