// PLAIN decoding (Parquet spec "Plain"): fixed-width little-endian values, bit-packed booleans,
// length-prefixed BYTE_ARRAY, FIXED_LEN_BYTE_ARRAY and INT96 (12 bytes, kept as bytes).
#pragma once

#include <cstdint>
#include <span>

#include "jp/core/status.h"
#include "jp/io/parquet_types.h"

namespace jp::io {

class Column;

// Appends `count` PLAIN-encoded values of `type` from `data` to the value storage of `out`
// (not to its slot count or validity). Trailing bytes after the values are allowed
// (fastparquet writes eight zero bytes after them); too few bytes are an error. The byte
// count is checked before anything is allocated for the values.
Status decode_plain(PhysicalType type, int32_t type_length, std::span<const uint8_t> data,
                    int64_t count, Column* out);

}  // namespace jp::io
