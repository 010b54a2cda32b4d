// Decoder of the RLE / bit-packed hybrid encoding (Parquet spec, "Run Length Encoding /
// Bit-Packing Hybrid"), used for definition and repetition levels, dictionary indices and
// RLE booleans. Bit widths 0..32.
//
// Bit-packed runs are unpacked eight values (one group) at a time with a width-specialised
// kernel, straight into the caller's buffer; RLE runs are filled in bulk.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace jp::io {

class RleHybridDecoder {
 public:
  // `bytes` holds the runs (no length prefix). A bit width above 32 fails on the first decode.
  RleHybridDecoder(std::span<const uint8_t> bytes, int bit_width);

  // Decodes the next `count` values, continuing where the previous call stopped. Values that
  // the last run holds beyond what is asked for are not an error: writers pad the last
  // bit-packed group to eight values (and pyarrow's runs decode up to seven values past the
  // page's num_values). False when the runs end before `count` values or are malformed;
  // error() says why. T must be wide enough for the bit width.
  template <typename T>
  bool decode(T* out, size_t count);

  const char* error() const { return error_ != nullptr ? error_ : "no error"; }
  int bit_width() const { return bit_width_; }

 private:
  bool next_run();
  template <typename T>
  void unpack_packed(T* out, size_t count);

  std::span<const uint8_t> bytes_;
  size_t pos_ = 0;
  int bit_width_ = 0;
  bool is_rle_run_ = false;
  uint64_t run_remaining_ = 0;  // values left in the current run
  uint32_t rle_value_ = 0;
  const uint8_t* packed_begin_ = nullptr;  // start of the current bit-packed run
  size_t packed_bytes_ = 0;                // bytes of it that exist in the buffer
  uint64_t packed_index_ = 0;              // values of it already consumed
  const char* error_ = nullptr;
};

}  // namespace jp::io
