#include "jp/io/thrift_compact_reader.h"

#include <array>
#include <cstring>
#include <limits>

namespace jp::io {

std::string_view to_string(ThriftType type) {
  static constexpr std::array<std::string_view, 14> kNames = {
      "stop",   "bool",   "bool", "byte", "i16", "i32",    "i64",
      "double", "binary", "list", "set",  "map", "struct", "uuid"};
  const auto index = static_cast<size_t>(type);
  return index < kNames.size() ? kNames[index] : std::string_view("invalid");
}

namespace {

int64_t zigzag_decode(uint64_t value) {
  return static_cast<int64_t>(value >> 1) ^ -static_cast<int64_t>(value & 1);
}

// Smallest encoded size of one value of this type: lists claiming more elements than the
// remaining bytes could hold are rejected before anything is allocated for them.
size_t min_encoded_size(ThriftType type) {
  switch (type) {
    case ThriftType::kDouble:
      return 8;
    case ThriftType::kUuid:
      return 16;
    default:
      return 1;
  }
}

bool is_valid_element_type(uint8_t type) {
  return type >= static_cast<uint8_t>(ThriftType::kBoolTrue) &&
         type <= static_cast<uint8_t>(ThriftType::kUuid);
}

}  // namespace

ThriftCompactReader::ThriftCompactReader(std::span<const uint8_t> bytes) : bytes_(bytes) {}

void ThriftCompactReader::fail(std::string_view cause) {
  if (!error_.empty()) return;
  std::string where = scopes_.empty() ? std::string("value") : std::string(scopes_.back().name);
  if (!scopes_.empty() && current_field_id_ != 0) {
    where += " field " + std::to_string(current_field_id_);
  }
  error_ = where + ": " + std::string(cause);
  pos_ = bytes_.size();
}

void ThriftCompactReader::fail_struct(std::string_view cause) {
  current_field_id_ = 0;
  fail(cause);
}

uint8_t ThriftCompactReader::read_byte() {
  if (pos_ >= bytes_.size()) {
    fail("unexpected end of data");
    return 0;
  }
  return bytes_[pos_++];
}

uint64_t ThriftCompactReader::read_varint(int max_bytes) {
  uint64_t value = 0;
  for (int shift = 0, count = 0; count < max_bytes; ++count, shift += 7) {
    if (pos_ >= bytes_.size()) {
      fail("varint runs past the end of data");
      return 0;
    }
    const uint8_t byte = bytes_[pos_++];
    value |= static_cast<uint64_t>(byte & 0x7f) << shift;
    if ((byte & 0x80) == 0) return value;
  }
  fail("varint too long");
  return 0;
}

void ThriftCompactReader::begin_struct(const char* name) {
  scopes_.push_back({name, current_field_id_});
  current_field_id_ = 0;
  if (scopes_.size() > static_cast<size_t>(kMaxDepth)) fail("structs nested too deeply");
}

void ThriftCompactReader::end_struct() {
  if (scopes_.empty()) return;
  current_field_id_ = scopes_.back().last_field_id;
  scopes_.pop_back();
}

bool ThriftCompactReader::next_field(Field* field) {
  if (!ok()) return false;
  const uint8_t header = read_byte();
  if (!ok() || header == 0) return false;
  const uint8_t type = header & 0x0f;
  const int delta = header >> 4;
  int32_t id = 0;
  if (delta == 0) {
    id = static_cast<int32_t>(zigzag_decode(read_varint(3)));
  } else {
    id = current_field_id_ + delta;
  }
  if (!ok()) return false;
  if (id < std::numeric_limits<int16_t>::min() || id > std::numeric_limits<int16_t>::max()) {
    fail("field id out of range");
    return false;
  }
  current_field_id_ = static_cast<int16_t>(id);
  if (!is_valid_element_type(type)) {
    fail("invalid wire type " + std::to_string(type));
    return false;
  }
  field->id = static_cast<int16_t>(id);
  field->type = static_cast<ThriftType>(type);
  return true;
}

bool ThriftCompactReader::check_type(const Field& field, ThriftType expected) {
  const bool is_bool_field =
      field.type == ThriftType::kBoolTrue || field.type == ThriftType::kBoolFalse;
  const bool matches = expected == ThriftType::kBoolTrue ? is_bool_field : field.type == expected;
  if (!matches) {
    fail("wire type " + std::string(to_string(field.type)) + ", expected " +
         std::string(to_string(expected)));
  }
  return matches && ok();
}

bool ThriftCompactReader::read_bool(const Field& field) {
  // In a field header the value is the type itself.
  return check_type(field, ThriftType::kBoolTrue) && field.type == ThriftType::kBoolTrue;
}

int16_t ThriftCompactReader::read_i16(const Field& field) {
  if (!check_type(field, ThriftType::kI16)) return 0;
  const int64_t value = zigzag_decode(read_varint(3));
  if (value < std::numeric_limits<int16_t>::min() || value > std::numeric_limits<int16_t>::max()) {
    fail("i16 out of range");
    return 0;
  }
  return static_cast<int16_t>(value);
}

int32_t ThriftCompactReader::read_i32(const Field& field) {
  if (!check_type(field, ThriftType::kI32)) return 0;
  return read_i32_value();
}

int64_t ThriftCompactReader::read_i64(const Field& field) {
  if (!check_type(field, ThriftType::kI64)) return 0;
  return read_i64_value();
}

std::string_view ThriftCompactReader::read_binary(const Field& field) {
  if (!check_type(field, ThriftType::kBinary)) return {};
  return read_binary_value();
}

uint32_t ThriftCompactReader::read_list(const Field& field, ThriftType element_type) {
  if (field.type != ThriftType::kList && field.type != ThriftType::kSet) {
    check_type(field, ThriftType::kList);
    return 0;
  }
  const ListHeader header = read_list_header();
  if (!ok()) return 0;
  const bool element_is_bool =
      header.element_type == ThriftType::kBoolTrue || header.element_type == ThriftType::kBoolFalse;
  const bool matches =
      element_type == ThriftType::kBoolTrue ? element_is_bool : header.element_type == element_type;
  // An empty list may carry any element type.
  if (!matches && header.size > 0) {
    fail("list of " + std::string(to_string(header.element_type)) + ", expected list of " +
         std::string(to_string(element_type)));
    return 0;
  }
  return header.size;
}

bool ThriftCompactReader::enter_struct(const Field& field, const char* name) {
  if (!check_type(field, ThriftType::kStruct)) return false;
  begin_struct(name);
  return true;
}

int32_t ThriftCompactReader::read_i32_value() {
  const int64_t value = zigzag_decode(read_varint(5));
  if (value < std::numeric_limits<int32_t>::min() || value > std::numeric_limits<int32_t>::max()) {
    fail("i32 out of range");
    return 0;
  }
  return static_cast<int32_t>(value);
}

int64_t ThriftCompactReader::read_i64_value() { return zigzag_decode(read_varint(10)); }

std::string_view ThriftCompactReader::read_binary_value() {
  const uint64_t length = read_varint(5);
  if (!ok()) return {};
  if (length > remaining()) {
    fail("binary of " + std::to_string(length) + " bytes but only " + std::to_string(remaining()) +
         " remain");
    return {};
  }
  const std::string_view value(reinterpret_cast<const char*>(bytes_.data() + pos_), length);
  pos_ += length;
  return value;
}

bool ThriftCompactReader::read_bool_value() {
  // Lists hold one byte per bool; writers disagree on false (0 or 2), both are accepted.
  const uint8_t byte = read_byte();
  if (byte > 2) fail("invalid bool byte " + std::to_string(byte));
  return byte == 1;
}

ThriftCompactReader::ListHeader ThriftCompactReader::read_list_header() {
  ListHeader header;
  const uint8_t byte = read_byte();
  if (!ok()) return header;
  uint64_t size = byte >> 4;
  if (size == 15) size = read_varint(5);
  const uint8_t type = byte & 0x0f;
  if (!ok()) return header;
  if (!is_valid_element_type(type)) {
    fail("invalid list element type " + std::to_string(type));
    return header;
  }
  header.element_type = static_cast<ThriftType>(type);
  if (size > remaining() / min_encoded_size(header.element_type)) {
    fail("list of " + std::to_string(size) + " elements but only " + std::to_string(remaining()) +
         " bytes remain");
    return header;
  }
  header.size = static_cast<uint32_t>(size);
  return header;
}

void ThriftCompactReader::skip(ThriftType type) {
  skip_value(type, static_cast<int>(scopes_.size()));
}

void ThriftCompactReader::skip_value(ThriftType type, int depth) {
  if (!ok()) return;
  if (depth > kMaxDepth) {
    fail("values nested too deeply");
    return;
  }
  switch (type) {
    case ThriftType::kBoolTrue:
    case ThriftType::kBoolFalse:
      // A bool field carries its value in its header: nothing to skip. (Bool list and map
      // elements are single bytes, read with read_bool_value() below.)
      return;
    case ThriftType::kByte:
      read_byte();
      return;
    case ThriftType::kI16:
    case ThriftType::kI32:
    case ThriftType::kI64:
      read_varint(10);
      return;
    case ThriftType::kDouble:
    case ThriftType::kUuid: {
      const size_t size = min_encoded_size(type);
      if (remaining() < size) {
        fail("unexpected end of data");
        return;
      }
      pos_ += size;
      return;
    }
    case ThriftType::kBinary:
      read_binary_value();
      return;
    case ThriftType::kList:
    case ThriftType::kSet: {
      const ListHeader header = read_list_header();
      for (uint32_t i = 0; i < header.size && ok(); ++i) {
        if (header.element_type == ThriftType::kBoolTrue ||
            header.element_type == ThriftType::kBoolFalse) {
          read_bool_value();
        } else {
          skip_value(header.element_type, depth + 1);
        }
      }
      return;
    }
    case ThriftType::kMap: {
      const uint64_t size = read_varint(5);
      if (!ok() || size == 0) return;
      const uint8_t types = read_byte();
      const uint8_t key_type = types >> 4;
      const uint8_t value_type = types & 0x0f;
      if (!ok()) return;
      if (!is_valid_element_type(key_type) || !is_valid_element_type(value_type)) {
        fail("invalid map element types");
        return;
      }
      if (size > remaining() / 2) {
        fail("map of " + std::to_string(size) + " entries but only " + std::to_string(remaining()) +
             " bytes remain");
        return;
      }
      for (uint64_t i = 0; i < size && ok(); ++i) {
        for (const uint8_t element : {key_type, value_type}) {
          const auto element_type = static_cast<ThriftType>(element);
          if (element_type == ThriftType::kBoolTrue || element_type == ThriftType::kBoolFalse) {
            read_bool_value();
          } else {
            skip_value(element_type, depth + 1);
          }
        }
      }
      return;
    }
    case ThriftType::kStruct: {
      begin_struct("struct");
      Field field;
      while (next_field(&field)) {
        skip_value(field.type, depth + 1);
      }
      end_struct();
      return;
    }
    case ThriftType::kStop:
      fail("unexpected stop");
      return;
  }
  fail("invalid wire type");
}

}  // namespace jp::io
