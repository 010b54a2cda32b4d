#include "jp/io/thrift_compact_writer.h"

#include <utility>

namespace jp::io {

namespace {
uint64_t zigzag_encode(int64_t value) {
  return (static_cast<uint64_t>(value) << 1) ^ static_cast<uint64_t>(value >> 63);
}
}  // namespace

void ThriftCompactWriter::begin_struct() {
  last_ids_.push_back(last_id_);
  last_id_ = 0;
}

void ThriftCompactWriter::end_struct() {
  bytes_.push_back(0);
  if (!last_ids_.empty()) {
    last_id_ = last_ids_.back();
    last_ids_.pop_back();
  }
}

void ThriftCompactWriter::field_header(int16_t id, ThriftType type) {
  const int delta = id - last_id_;
  if (delta > 0 && delta <= 15) {
    bytes_.push_back(static_cast<uint8_t>((delta << 4) | static_cast<uint8_t>(type)));
  } else {
    bytes_.push_back(static_cast<uint8_t>(type));
    varint(zigzag_encode(id));
  }
  last_id_ = id;
}

void ThriftCompactWriter::field_struct_begin(int16_t id) {
  field_header(id, ThriftType::kStruct);
  begin_struct();
}

void ThriftCompactWriter::field_bool(int16_t id, bool value) {
  field_header(id, value ? ThriftType::kBoolTrue : ThriftType::kBoolFalse);
}

void ThriftCompactWriter::field_i16(int16_t id, int16_t value) {
  field_header(id, ThriftType::kI16);
  varint(zigzag_encode(value));
}

void ThriftCompactWriter::field_i32(int16_t id, int32_t value) {
  field_header(id, ThriftType::kI32);
  i32_value(value);
}

void ThriftCompactWriter::field_i64(int16_t id, int64_t value) {
  field_header(id, ThriftType::kI64);
  i64_value(value);
}

void ThriftCompactWriter::field_binary(int16_t id, std::string_view value) {
  field_header(id, ThriftType::kBinary);
  binary_value(value);
}

void ThriftCompactWriter::field_list_begin(int16_t id, ThriftType element_type, uint32_t size) {
  field_header(id, ThriftType::kList);
  list_header(element_type, size);
}

void ThriftCompactWriter::i32_value(int32_t value) { varint(zigzag_encode(value)); }

void ThriftCompactWriter::i64_value(int64_t value) { varint(zigzag_encode(value)); }

void ThriftCompactWriter::binary_value(std::string_view value) {
  varint(value.size());
  bytes_.insert(bytes_.end(), value.begin(), value.end());
}

void ThriftCompactWriter::list_header(ThriftType element_type, uint32_t size) {
  if (size < 15) {
    bytes_.push_back(static_cast<uint8_t>((size << 4) | static_cast<uint8_t>(element_type)));
  } else {
    bytes_.push_back(static_cast<uint8_t>(0xf0 | static_cast<uint8_t>(element_type)));
    varint(size);
  }
}

void ThriftCompactWriter::varint(uint64_t value) {
  while (value >= 0x80) {
    bytes_.push_back(static_cast<uint8_t>(value | 0x80));
    value >>= 7;
  }
  bytes_.push_back(static_cast<uint8_t>(value));
}

}  // namespace jp::io
