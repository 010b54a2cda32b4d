#include "jp/io/column.h"

#include <algorithm>

#include "jp/core/check.h"

namespace jp::io {

namespace {
void check_type(const Column& column, PhysicalType expected) {
  JP_CHECK(column.type() == expected, "column '", column.name(), "' is ", to_string(column.type()),
           ", not ", to_string(expected));
}
}  // namespace

int64_t Column::num_rows() const {
  if (descriptor_.is_list) {
    return list_offsets_.empty() ? 0 : static_cast<int64_t>(list_offsets_.size()) - 1;
  }
  return num_slots_;
}

int64_t Column::null_count() const {
  return static_cast<int64_t>(std::count(validity_.begin(), validity_.end(), uint8_t{0}));
}

std::span<const uint8_t> Column::bools() const {
  check_type(*this, PhysicalType::kBoolean);
  return bool_values_;
}

std::span<const int32_t> Column::int32s() const {
  check_type(*this, PhysicalType::kInt32);
  return int32_values_;
}

std::span<const int64_t> Column::int64s() const {
  check_type(*this, PhysicalType::kInt64);
  return int64_values_;
}

std::span<const float> Column::floats() const {
  check_type(*this, PhysicalType::kFloat);
  return float_values_;
}

std::span<const double> Column::doubles() const {
  check_type(*this, PhysicalType::kDouble);
  return double_values_;
}

std::string_view Column::bytes(int64_t slot) const {
  JP_CHECK(stores_bytes(type()), "column '", name(), "' is ", to_string(type()),
           ", not a byte array");
  JP_CHECK(slot >= 0 && slot < num_slots_, "slot ", slot, " out of range [0, ", num_slots_, ")");
  const int64_t begin = byte_offsets_[slot];
  return {byte_data_.data() + begin, static_cast<size_t>(byte_offsets_[slot + 1] - begin)};
}

std::span<const int64_t> Column::list_offsets() const {
  JP_CHECK(descriptor_.is_list, "column '", name(), "' is not a LIST column");
  return list_offsets_;
}

bool Column::list_valid(int64_t row) const {
  JP_CHECK(descriptor_.is_list, "column '", name(), "' is not a LIST column");
  return list_validity_.empty() || list_validity_[row] != 0;
}

}  // namespace jp::io
