// Page compression codecs: UNCOMPRESSED, SNAPPY (raw block, no framing), GZIP (zlib; inflate
// autodetects gzip and zlib headers), ZSTD. Errors are causes without context (the page
// decoder adds file and column).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "jp/core/status.h"
#include "jp/io/parquet_types.h"

namespace jp::io {

bool is_supported_codec(Codec codec);

// Decompresses `input`, which must decode to exactly `expected_size` bytes (the page header's
// uncompressed size), into `output` (resized to expected_size). The claimed size is checked
// before anything is allocated for it: against the Snappy block's own length header, and for
// GZIP/ZSTD against the largest ratio a page plausibly has; the inflaters grow their output
// with what they actually produce and never write past expected_size.
Status decompress(Codec codec, std::span<const uint8_t> input, size_t expected_size,
                  std::vector<uint8_t>* output);

// Compresses `input` with `codec` into `output` (replacing its contents).
Status compress(Codec codec, std::span<const uint8_t> input, std::vector<uint8_t>* output);

}  // namespace jp::io
