// A strict decoder of the Thrift compact protocol (thrift/doc/specs/thrift-compact-protocol.md),
// the encoding of Parquet's footer and page headers.
//
// It is built for untrusted input: nesting depth is bounded, list, map and binary sizes are
// checked against the bytes that remain before anyone allocates for them, varints are limited
// to their width, and unknown fields of every type can be skipped. Errors are sticky: the first
// one is kept, every later read returns a zero value, next_field() reports the end of the
// struct and lists have no elements, so parsing loops always terminate and the caller checks
// ok() once at the end.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace jp::io {

enum class ThriftType : uint8_t {
  kStop = 0,
  kBoolTrue = 1,
  kBoolFalse = 2,
  kByte = 3,
  kI16 = 4,
  kI32 = 5,
  kI64 = 6,
  kDouble = 7,
  kBinary = 8,
  kList = 9,
  kSet = 10,
  kMap = 11,
  kStruct = 12,
  kUuid = 13,
};

std::string_view to_string(ThriftType type);

class ThriftCompactReader {
 public:
  // Parquet's deepest legitimate nesting (FileMetaData > RowGroup > ColumnChunk >
  // ColumnMetaData > Statistics, LogicalType > TimeUnit) is far below this.
  static constexpr int kMaxDepth = 32;

  explicit ThriftCompactReader(std::span<const uint8_t> bytes);

  bool ok() const { return error_.empty(); }
  // "<struct> field <id>: <cause>" for the first failure.
  const std::string& error() const { return error_; }
  // Records a failure (the first one wins) and stops all further reading.
  void fail(std::string_view cause);
  // Like fail(), naming only the current struct (for checks after its last field).
  void fail_struct(std::string_view cause);
  size_t position() const { return pos_; }
  size_t remaining() const { return bytes_.size() - pos_; }

  struct Field {
    int16_t id = 0;
    ThriftType type = ThriftType::kStop;
  };
  struct ListHeader {
    ThriftType element_type = ThriftType::kStop;
    uint32_t size = 0;
  };

  // Structs. `name` (a string literal) is used in error messages. Every begin_struct() must be
  // matched by end_struct(), also after an error.
  void begin_struct(const char* name);
  void end_struct();
  // Reads the next field header of the current struct; false at its STOP or after an error.
  bool next_field(Field* field);

  // Typed reads of the value of `field`; a different wire type is an error.
  bool read_bool(const Field& field);
  int16_t read_i16(const Field& field);
  int32_t read_i32(const Field& field);
  int64_t read_i64(const Field& field);
  std::string_view read_binary(const Field& field);
  // A list field whose elements have `element_type`; size 0 on error.
  uint32_t read_list(const Field& field, ThriftType element_type);
  // Enters a struct-typed field; false (and no struct entered) on a wire type mismatch.
  bool enter_struct(const Field& field, const char* name);

  // Bare values (list elements).
  int32_t read_i32_value();
  int64_t read_i64_value();
  std::string_view read_binary_value();
  bool read_bool_value();
  ListHeader read_list_header();

  // Skips one value of the given wire type (recursively, depth bounded).
  void skip(ThriftType type);

 private:
  uint64_t read_varint(int max_bytes);
  uint8_t read_byte();
  bool check_type(const Field& field, ThriftType expected);
  void skip_value(ThriftType type, int depth);

  std::span<const uint8_t> bytes_;
  size_t pos_ = 0;
  std::string error_;
  struct Scope {
    const char* name;
    int16_t last_field_id;
  };
  std::vector<Scope> scopes_;
  int16_t current_field_id_ = 0;
};

}  // namespace jp::io
