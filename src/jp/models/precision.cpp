#include "jp/models/precision.h"

#include <ATen/autocast_mode.h>
#include <torch/version.h>

namespace jp::models {

bool bf16_autocast_available() { return TORCH_VERSION_MAJOR >= 2; }

Status check_precision_available(Precision precision) {
  if (precision == Precision::kBf16 && !bf16_autocast_available()) {
    return Error("precision 'bf16' needs LibTorch >= 2 (this build has LibTorch " +
                 std::string(TORCH_VERSION) +
                 "); build against the PyPI wheel: JP_TORCH=pip scripts/setup");
  }
  return {};
}

Expected<Precision> parse_precision(const std::string& text) {
  const auto parsed = parse_enum<Precision>(kPrecisionNames, text);
  if (!parsed) {
    return Error("precision '" + text + "': not a precision (" +
                 enum_choices<Precision>(kPrecisionNames, " or ") + ")");
  }
  JP_RETURN_IF_ERROR(check_precision_available(*parsed));
  return *parsed;
}

const char* to_string(Precision precision) {
  return enum_name<Precision>(kPrecisionNames, precision);
}

AutocastGuard::AutocastGuard(const torch::Device& device, Precision precision) {
  if (precision != Precision::kBf16) return;
#if TORCH_VERSION_MAJOR >= 2
  type_ = device.type();
  previous_enabled_ = at::autocast::is_autocast_enabled(type_);
  previous_dtype_ = at::autocast::get_autocast_dtype(type_);
  at::autocast::set_autocast_enabled(type_, true);
  at::autocast::set_autocast_dtype(type_, at::kBFloat16);
  at::autocast::increment_nesting();
  active_ = true;
#else
  (void)device;
  JP_CHECK(false, "bf16 autocast needs LibTorch >= 2 (parse_precision refuses it)");
#endif
}

AutocastGuard::~AutocastGuard() {
#if TORCH_VERSION_MAJOR >= 2
  if (!active_) return;
  if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
  at::autocast::set_autocast_enabled(type_, previous_enabled_);
  at::autocast::set_autocast_dtype(type_, previous_dtype_);
#endif
}

AutocastSuspend::AutocastSuspend(const torch::Device& device) {
#if TORCH_VERSION_MAJOR >= 2
  type_ = device.type();
  if (!at::autocast::is_autocast_enabled(type_)) return;
  at::autocast::set_autocast_enabled(type_, false);
  suspended_ = true;
#else
  (void)device;
#endif
}

AutocastSuspend::~AutocastSuspend() {
#if TORCH_VERSION_MAJOR >= 2
  if (suspended_) at::autocast::set_autocast_enabled(type_, true);
#endif
}

bool autocast_active(const torch::Device& device) {
#if TORCH_VERSION_MAJOR >= 2
  return at::autocast::is_autocast_enabled(device.type());
#else
  (void)device;
  return false;
#endif
}

torch::Tensor fp32_input(const torch::Tensor& t) {
  if (!t.defined() || !t.is_floating_point() || t.scalar_type() == torch::kFloat32 ||
      t.scalar_type() == torch::kFloat64) {
    return t;
  }
  return t.to(torch::kFloat32);
}

}  // namespace jp::models
