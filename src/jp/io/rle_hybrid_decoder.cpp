#include "jp/io/rle_hybrid_decoder.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <utility>

namespace jp::io {

namespace {

// Unpacks one group of eight W-bit values (LSB first). Reads W + 8 bytes from `in`: callers
// pass a padded copy when the buffer does not extend that far.
template <int W, typename T>
void unpack8(const uint8_t* in, T* out) {
  if constexpr (W == 0) {
    for (int i = 0; i < 8; ++i) out[i] = 0;
  } else {
    constexpr uint64_t kMask = (uint64_t{1} << W) - 1;
    for (int i = 0; i < 8; ++i) {
      const int bit = i * W;
      uint64_t word;
      std::memcpy(&word, in + (bit >> 3), sizeof(word));
      out[i] = static_cast<T>((word >> (bit & 7)) & kMask);
    }
  }
}

template <typename T>
using Unpack8 = void (*)(const uint8_t*, T*);

template <typename T, size_t... W>
constexpr std::array<Unpack8<T>, sizeof...(W)> make_unpack_table(std::index_sequence<W...>) {
  return {&unpack8<static_cast<int>(W), T>...};
}

template <typename T>
constexpr auto kUnpackTable = make_unpack_table<T>(std::make_index_sequence<33>());

}  // namespace

RleHybridDecoder::RleHybridDecoder(std::span<const uint8_t> bytes, int bit_width)
    : bytes_(bytes), bit_width_(bit_width) {}

bool RleHybridDecoder::next_run() {
  uint64_t header = 0;
  for (int shift = 0;; shift += 7) {
    if (shift > 28) {
      error_ = "run header varint too long";
      return false;
    }
    if (pos_ >= bytes_.size()) {
      error_ = "runs end before all values were decoded";
      return false;
    }
    const uint8_t byte = bytes_[pos_++];
    header |= static_cast<uint64_t>(byte & 0x7f) << shift;
    if ((byte & 0x80) == 0) break;
  }
  if (header > 0xffffffffu) {
    error_ = "run header out of range";
    return false;
  }
  if ((header & 1) == 0) {
    is_rle_run_ = true;
    run_remaining_ = header >> 1;
    const size_t value_bytes = static_cast<size_t>((bit_width_ + 7) / 8);
    if (bytes_.size() - pos_ < value_bytes) {
      error_ = "RLE run value truncated";
      return false;
    }
    uint32_t value = 0;
    for (size_t i = 0; i < value_bytes; ++i) {
      value |= static_cast<uint32_t>(bytes_[pos_ + i]) << (8 * i);
    }
    pos_ += value_bytes;
    if (bit_width_ < 32 && (value >> bit_width_) != 0) {
      error_ = "RLE run value exceeds the bit width";
      return false;
    }
    rle_value_ = value;
  } else {
    is_rle_run_ = false;
    const uint64_t groups = header >> 1;
    const uint64_t run_bytes = groups * static_cast<uint64_t>(bit_width_);
    const size_t available = bytes_.size() - pos_;
    packed_begin_ = bytes_.data() + pos_;
    packed_index_ = 0;
    if (run_bytes <= available) {
      packed_bytes_ = static_cast<size_t>(run_bytes);
      run_remaining_ = groups * 8;
    } else {
      // A truncated last run: only the values whose bits are all present are usable.
      packed_bytes_ = available;
      run_remaining_ = available * 8 / static_cast<uint64_t>(bit_width_);
    }
    pos_ += packed_bytes_;
  }
  return true;
}

template <typename T>
void RleHybridDecoder::unpack_packed(T* out, size_t count) {
  const auto unpack = kUnpackTable<T>[bit_width_];
  const size_t width = static_cast<size_t>(bit_width_);
  const uint8_t* const buffer_end = bytes_.data() + bytes_.size();
  T group[8];
  while (count > 0) {
    const uint64_t group_index = packed_index_ / 8;
    const size_t in_group = static_cast<size_t>(packed_index_ % 8);
    const uint8_t* src = packed_begin_ + group_index * width;
    // The kernel reads width + 8 bytes; near the end of the buffer (or of a truncated run)
    // it works on a zero-padded copy of the group.
    uint8_t padded[48];
    const size_t group_bytes_present =
        std::min(width, packed_bytes_ - std::min<size_t>(packed_bytes_, group_index * width));
    if (static_cast<size_t>(buffer_end - src) < width + 8 || group_bytes_present < width) {
      std::memset(padded, 0, sizeof(padded));
      if (group_bytes_present > 0) std::memcpy(padded, src, group_bytes_present);
      src = padded;
    }
    if (in_group == 0 && count >= 8) {
      unpack(src, out);
      out += 8;
      count -= 8;
      packed_index_ += 8;
    } else {
      unpack(src, group);
      const size_t take = std::min(count, 8 - in_group);
      std::copy_n(group + in_group, take, out);
      out += take;
      count -= take;
      packed_index_ += take;
    }
  }
}

template <typename T>
bool RleHybridDecoder::decode(T* out, size_t count) {
  if (error_ != nullptr) return false;
  if (bit_width_ < 0 || bit_width_ > 32) {
    error_ = "bit width out of range 0..32";
    return false;
  }
  if (bit_width_ > static_cast<int>(8 * sizeof(T))) {
    error_ = "bit width too large for the value type";
    return false;
  }
  while (count > 0) {
    if (run_remaining_ == 0) {
      if (!next_run()) return false;
      continue;
    }
    const size_t take = static_cast<size_t>(std::min<uint64_t>(run_remaining_, count));
    if (is_rle_run_) {
      std::fill_n(out, take, static_cast<T>(rle_value_));
    } else {
      unpack_packed(out, take);
    }
    out += take;
    count -= take;
    run_remaining_ -= take;
  }
  return true;
}

template bool RleHybridDecoder::decode<uint8_t>(uint8_t*, size_t);
template bool RleHybridDecoder::decode<uint16_t>(uint16_t*, size_t);
template bool RleHybridDecoder::decode<uint32_t>(uint32_t*, size_t);

}  // namespace jp::io
