// Mixed precision (`run.precision`): fp32, or bf16 autocast of the forward pass and the loss with
// fp32 master weights and fp32 Adam state. Autocast is LibTorch's own (at::autocast): matrix
// products and convolutions run in bfloat16, reductions and losses that LibTorch lists as
// fp32-only stay in fp32. It needs LibTorch >= 2 (the per-device autocast API; Debian's 1.13 has
// an older CPU autocast with another op coverage, which jointpred does not use).
#pragma once

#include <torch/types.h>

#include <string>

#include "jp/core/enum_names.h"
#include "jp/core/status.h"

namespace jp::models {

enum class Precision { kFp32, kBf16 };
inline constexpr EnumName<Precision> kPrecisionNames[] = {{Precision::kFp32, "fp32"},
                                                          {Precision::kBf16, "bf16"}};

// "fp32" or "bf16"; an error names the text, or says why bf16 is not available in this build.
Expected<Precision> parse_precision(const std::string& text);
// Whether this build can run `precision`; the error says why not (bf16 before LibTorch 2).
Status check_precision_available(Precision precision);
const char* to_string(Precision precision);
// Whether this build can run bf16 autocast (LibTorch >= 2).
bool bf16_autocast_available();

// Autocast on `device`'s type for its lifetime when `precision` is bf16 (nothing for fp32). It
// restores the previous state and clears the autocast weight cache when it ends.
class AutocastGuard {
 public:
  AutocastGuard(const torch::Device& device, Precision precision);
  ~AutocastGuard();
  AutocastGuard(const AutocastGuard&) = delete;
  AutocastGuard& operator=(const AutocastGuard&) = delete;

 private:
  bool active_ = false;
  c10::DeviceType type_ = c10::DeviceType::CPU;
  bool previous_enabled_ = false;
  c10::ScalarType previous_dtype_ = c10::ScalarType::BFloat16;
};

// Autocast off for its lifetime on `device`'s type (nothing when it was off). The trajectory heads
// run inside one, on fp32 inputs (fp32_input): their outputs are metres, and bf16's 8-bit
// mantissa would round a 30 m end point to 0.125 m, enough to flip the winner-takes-all choice of
// the best mode from one step to the next. The heads are a few small matrix products; the
// encoders and the SFT layers, where the time goes, stay in bf16.
class AutocastSuspend {
 public:
  explicit AutocastSuspend(const torch::Device& device);
  ~AutocastSuspend();
  AutocastSuspend(const AutocastSuspend&) = delete;
  AutocastSuspend& operator=(const AutocastSuspend&) = delete;

 private:
  bool suspended_ = false;
  c10::DeviceType type_ = c10::DeviceType::CPU;
};

// Whether autocast is on for `device`'s type now (always false on LibTorch 1.13, where jointpred
// never turns it on).
bool autocast_active(const torch::Device& device);

// `t` as float32 when it is a lower-precision floating tensor (bf16 / fp16 from autocast).
torch::Tensor fp32_input(const torch::Tensor& t);

}  // namespace jp::models
