// The decoded values of one leaf column (what ParquetFile::read_column returns).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "jp/io/parquet_types.h"

namespace jp::io {

// The decoded values of one leaf column over all row groups.
//
// Flat columns: one slot per row; `valid(row)` says whether the row is non-null. Values are
// stored densely for every slot (a null slot holds a zero / empty value), so `doubles()[row]`
// is the value of `row`.
// LIST columns: `list_offsets()` has num_rows + 1 entries; row r's elements are the slots
// [list_offsets[r], list_offsets[r+1]); `list_valid(r)` is false for a null list; element slots
// have their own validity (`valid(slot)`).
class Column {
 public:
  const ColumnDescriptor& descriptor() const { return descriptor_; }
  const std::string& name() const { return descriptor_.name; }
  PhysicalType type() const { return descriptor_.type; }
  int64_t num_slots() const { return num_slots_; }
  // Rows: slots of a flat column, lists of a LIST column.
  int64_t num_rows() const;

  bool valid(int64_t slot) const { return validity_.empty() || validity_[slot] != 0; }
  int64_t null_count() const;

  // Typed access; calling the accessor of another physical type throws ContractError.
  std::span<const uint8_t> bools() const;   // BOOLEAN, 0/1
  std::span<const int32_t> int32s() const;  // INT32
  std::span<const int64_t> int64s() const;  // INT64
  std::span<const float> floats() const;    // FLOAT
  std::span<const double> doubles() const;  // DOUBLE
  // BYTE_ARRAY / FIXED_LEN_BYTE_ARRAY / INT96 (12 bytes): the bytes of one slot.
  std::string_view bytes(int64_t slot) const;

  // LIST columns only.
  std::span<const int64_t> list_offsets() const;
  bool list_valid(int64_t row) const;

  // True for BYTE_ARRAY, FIXED_LEN_BYTE_ARRAY and INT96: values live in byte_data_.
  static bool stores_bytes(PhysicalType type) {
    return type == PhysicalType::kByteArray || type == PhysicalType::kFixedLenByteArray ||
           type == PhysicalType::kInt96;
  }

  // Filled by the decoder.
  ColumnDescriptor descriptor_;
  int64_t num_slots_ = 0;
  std::vector<uint8_t> validity_;  // per slot; empty when no slot is null
  std::vector<uint8_t> bool_values_;
  std::vector<int32_t> int32_values_;
  std::vector<int64_t> int64_values_;
  std::vector<float> float_values_;
  std::vector<double> double_values_;
  std::vector<char> byte_data_;         // concatenated bytes of all slots
  std::vector<int64_t> byte_offsets_;   // num_slots + 1 offsets into byte_data_
  std::vector<int64_t> list_offsets_;   // LIST: num_rows + 1
  std::vector<uint8_t> list_validity_;  // LIST: per row; empty when no list is null
};

}  // namespace jp::io
