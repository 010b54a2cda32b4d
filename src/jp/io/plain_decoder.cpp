#include "jp/io/plain_decoder.h"

#include <cstring>
#include <string>

#include "jp/io/byte_util.h"
#include "jp/io/column.h"
#include "jp/io/value_iterators.h"

namespace jp::io {

namespace {

Status too_short(int64_t count, PhysicalType type, size_t available) {
  return Status::error("PLAIN data of " + std::to_string(available) + " bytes is too short for " +
                       std::to_string(count) + " " + std::string(to_string(type)) + " values");
}

template <typename T>
Status append_fixed(std::span<const uint8_t> data, int64_t count, PhysicalType type,
                    std::vector<T>* out) {
  if (static_cast<uint64_t>(count) > data.size() / sizeof(T)) {
    return too_short(count, type, data.size());
  }
  const auto n = static_cast<std::ptrdiff_t>(count);
  out->insert(out->end(), LoadIterator<T>(data.data(), 0), LoadIterator<T>(data.data(), n));
  return Status::ok();
}

Status append_fixed_bytes(std::span<const uint8_t> data, int64_t count, size_t width,
                          PhysicalType type, Column* out) {
  if (static_cast<uint64_t>(count) > data.size() / width) {
    return too_short(count, type, data.size());
  }
  const size_t total = static_cast<size_t>(count) * width;
  const int64_t base = out->byte_offsets_.back();
  out->byte_data_.insert(out->byte_data_.end(), data.begin(), data.begin() + total);
  out->byte_offsets_.reserve(out->byte_offsets_.size() + static_cast<size_t>(count));
  for (int64_t i = 1; i <= count; ++i) {
    out->byte_offsets_.push_back(base + i * static_cast<int64_t>(width));
  }
  return Status::ok();
}

Status append_byte_arrays(std::span<const uint8_t> data, int64_t count, Column* out) {
  // Every value takes at least its four-byte length.
  if (static_cast<uint64_t>(count) > data.size() / 4) {
    return too_short(count, PhysicalType::kByteArray, data.size());
  }
  // Pass 1 checks the lengths and records the offsets; pass 2 copies the bytes into storage
  // sized once.
  std::vector<int64_t>& offsets = out->byte_offsets_;
  const size_t first_offset = offsets.size();
  offsets.resize(first_offset + static_cast<size_t>(count));
  const int64_t base = offsets[first_offset - 1];
  int64_t total = 0;
  size_t pos = 0;
  for (int64_t i = 0; i < count; ++i) {
    if (data.size() - pos < 4) {
      offsets.resize(first_offset);
      return too_short(count, PhysicalType::kByteArray, data.size());
    }
    const uint32_t length = load_le<uint32_t>(data.data() + pos);
    pos += 4;
    if (length > data.size() - pos) {
      offsets.resize(first_offset);
      return Status::error("BYTE_ARRAY value " + std::to_string(i) + " of " +
                           std::to_string(length) + " bytes runs past the end of the page");
    }
    pos += length;
    total += length;
    offsets[first_offset + static_cast<size_t>(i)] = base + total;
  }
  if (total == 0) return Status::ok();  // all values empty (and memcpy wants real pointers)
  std::vector<char>& bytes = out->byte_data_;
  const size_t at = bytes.size();
  bytes.resize(at + static_cast<size_t>(total));
  char* dst = bytes.data() + at;
  pos = 0;
  int64_t previous = base;
  for (int64_t i = 0; i < count; ++i) {
    const int64_t end = offsets[first_offset + static_cast<size_t>(i)];
    const auto length = static_cast<size_t>(end - previous);
    std::memcpy(dst, data.data() + pos + 4, length);
    dst += length;
    pos += 4 + length;
    previous = end;
  }
  return Status::ok();
}

Status append_bools(std::span<const uint8_t> data, int64_t count, std::vector<uint8_t>* out) {
  if (static_cast<uint64_t>(count) > data.size() * uint64_t{8}) {
    return too_short(count, PhysicalType::kBoolean, data.size());
  }
  const size_t at = out->size();
  out->resize(at + static_cast<size_t>(count));
  uint8_t* dst = out->data() + at;
  for (int64_t i = 0; i < count; ++i) {
    dst[i] = static_cast<uint8_t>((data[static_cast<size_t>(i >> 3)] >> (i & 7)) & 1);
  }
  return Status::ok();
}

}  // namespace

Status decode_plain(PhysicalType type, int32_t type_length, std::span<const uint8_t> data,
                    int64_t count, Column* out) {
  if (count < 0) return Status::error("negative value count");
  switch (type) {
    case PhysicalType::kBoolean:
      return append_bools(data, count, &out->bool_values_);
    case PhysicalType::kInt32:
      return append_fixed(data, count, type, &out->int32_values_);
    case PhysicalType::kInt64:
      return append_fixed(data, count, type, &out->int64_values_);
    case PhysicalType::kFloat:
      return append_fixed(data, count, type, &out->float_values_);
    case PhysicalType::kDouble:
      return append_fixed(data, count, type, &out->double_values_);
    case PhysicalType::kInt96:
      return append_fixed_bytes(data, count, 12, type, out);
    case PhysicalType::kFixedLenByteArray:
      if (type_length <= 0) {
        return Status::error("FIXED_LEN_BYTE_ARRAY with type_length " +
                             std::to_string(type_length));
      }
      return append_fixed_bytes(data, count, static_cast<size_t>(type_length), type, out);
    case PhysicalType::kByteArray:
      return append_byte_arrays(data, count, out);
  }
  return Status::error("unknown physical type");
}

}  // namespace jp::io
