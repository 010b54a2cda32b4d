#include "jp/io/rle_hybrid_encoder.h"

#include <algorithm>
#include <bit>

#include "jp/core/check.h"

namespace jp::io {

namespace {
constexpr size_t kMaxGroupsPerRun = 63;

void put_varint(uint64_t value, std::vector<uint8_t>* out) {
  while (value >= 0x80) {
    out->push_back(static_cast<uint8_t>(value | 0x80));
    value >>= 7;
  }
  out->push_back(static_cast<uint8_t>(value));
}
}  // namespace

RleHybridEncoder::RleHybridEncoder(int bit_width) : bit_width_(bit_width) {
  JP_CHECK(bit_width >= 0 && bit_width <= 32, "bit width ", bit_width, " out of range 0..32");
}

int RleHybridEncoder::bit_width_for(uint32_t max_value) {
  return static_cast<int>(std::bit_width(max_value));
}

void RleHybridEncoder::put_rle_run(uint32_t value, uint64_t count,
                                   std::vector<uint8_t>* out) const {
  put_varint(count << 1, out);
  for (int byte = 0; byte < (bit_width_ + 7) / 8; ++byte) {
    out->push_back(static_cast<uint8_t>(value >> (8 * byte)));
  }
}

template <typename T>
void RleHybridEncoder::flush_packed(const std::vector<T>& values, std::vector<uint8_t>* out) const {
  size_t begin = 0;
  while (begin < values.size()) {
    const size_t count = std::min(values.size() - begin, kMaxGroupsPerRun * 8);
    const size_t groups = (count + 7) / 8;
    put_varint((groups << 1) | 1, out);
    uint64_t accumulator = 0;
    int bits = 0;
    for (size_t i = 0; i < groups * 8; ++i) {
      const uint64_t value = i < count ? static_cast<uint64_t>(values[begin + i]) : 0;
      accumulator |= value << bits;
      bits += bit_width_;
      while (bits >= 8) {
        out->push_back(static_cast<uint8_t>(accumulator));
        accumulator >>= 8;
        bits -= 8;
      }
    }
    begin += count;
  }
}

template <typename T>
void RleHybridEncoder::encode(std::span<const T> values, std::vector<uint8_t>* out) const {
  if (bit_width_ < 32) {
    for (const T value : values) {
      JP_CHECK((static_cast<uint64_t>(value) >> bit_width_) == 0, "value ", uint64_t{value},
               " does not fit in ", bit_width_, " bits");
    }
  }
  std::vector<T> pending;  // values waiting for a bit-packed run
  size_t i = 0;
  while (i < values.size()) {
    size_t run_end = i + 1;
    while (run_end < values.size() && values[run_end] == values[i]) ++run_end;
    size_t run = run_end - i;
    // A bit-packed run must hold whole groups before an RLE run can follow it.
    if (pending.size() % 8 != 0) {
      const size_t take = std::min(run, 8 - pending.size() % 8);
      pending.insert(pending.end(), values.begin() + i, values.begin() + i + take);
      i += take;
      run -= take;
      if (run == 0) continue;
    }
    if (run >= 8) {
      flush_packed(pending, out);
      pending.clear();
      put_rle_run(static_cast<uint32_t>(values[i]), run, out);
    } else {
      pending.insert(pending.end(), values.begin() + i, values.begin() + run_end);
    }
    i = run_end;
  }
  flush_packed(pending, out);
}

template void RleHybridEncoder::encode<uint8_t>(std::span<const uint8_t>,
                                                std::vector<uint8_t>*) const;
template void RleHybridEncoder::encode<uint32_t>(std::span<const uint32_t>,
                                                 std::vector<uint8_t>*) const;

}  // namespace jp::io
