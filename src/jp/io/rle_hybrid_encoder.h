// Encoder of the RLE / bit-packed hybrid encoding: repeats of eight or more values become RLE
// runs, everything else bit-packed runs of at most 63 groups (a one-byte run header, as
// parquet-cpp writes them); the last group is zero-padded.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace jp::io {

class RleHybridEncoder {
 public:
  // bit_width 0..32; every value must fit in it.
  explicit RleHybridEncoder(int bit_width);

  // Appends the runs for `values` to `out` (no length prefix).
  template <typename T>
  void encode(std::span<const T> values, std::vector<uint8_t>* out) const;

  // Bits needed for values up to max_value (0 for 0).
  static int bit_width_for(uint32_t max_value);

 private:
  template <typename T>
  void flush_packed(const std::vector<T>& values, std::vector<uint8_t>* out) const;
  void put_rle_run(uint32_t value, uint64_t count, std::vector<uint8_t>* out) const;

  int bit_width_ = 0;
};

}  // namespace jp::io
