// An encoder for the Thrift compact protocol: what the Parquet writer (and tests that build
// files by hand) use for the footer and page headers.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include "jp/io/thrift_compact_reader.h"

namespace jp::io {

class ThriftCompactWriter {
 public:
  // Structs: begin_struct() for the outermost struct and for struct list elements,
  // field_struct_begin() for a struct-typed field; end_struct() writes the STOP byte.
  void begin_struct();
  void end_struct();
  void field_struct_begin(int16_t id);

  void field_bool(int16_t id, bool value);
  void field_i16(int16_t id, int16_t value);
  void field_i32(int16_t id, int32_t value);
  void field_i64(int16_t id, int64_t value);
  void field_binary(int16_t id, std::string_view value);
  // A list field; the caller then writes `size` elements with the *_value functions (or
  // begin_struct()/end_struct() per element).
  void field_list_begin(int16_t id, ThriftType element_type, uint32_t size);
  // A field header with an arbitrary wire type (tests use it to write odd input).
  void field_header(int16_t id, ThriftType type);

  void i32_value(int32_t value);
  void i64_value(int64_t value);
  void binary_value(std::string_view value);
  void list_header(ThriftType element_type, uint32_t size);
  void varint(uint64_t value);
  void raw_byte(uint8_t byte) { bytes_.push_back(byte); }

  const std::vector<uint8_t>& bytes() const { return bytes_; }
  std::vector<uint8_t> take() { return std::move(bytes_); }

 private:
  std::vector<uint8_t> bytes_;
  std::vector<int16_t> last_ids_;
  int16_t last_id_ = 0;
};

}  // namespace jp::io
