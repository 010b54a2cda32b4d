// Decodes the pages of a column's chunks into a Column: dictionary pages, data pages v1 and
// v2, definition / repetition levels, PLAIN, dictionary and RLE (boolean) values, and the
// assembly of flat OPTIONAL / REQUIRED columns and LISTs of primitives.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "jp/core/status.h"
#include "jp/io/column.h"
#include "jp/io/parquet_types.h"

namespace jp::io {

// Bounds on what one column may decode, derived from the file size by the caller, so that a
// few bytes of RLE runs or repeated dictionary references cannot make the reader allocate
// without limit.
struct DecodeLimits {
  int64_t max_entries = 0;  // level entries (values, nulls, empty lists)
  int64_t max_bytes = 0;    // bytes of BYTE_ARRAY / FIXED_LEN_BYTE_ARRAY / INT96 values
};

class ColumnChunkDecoder {
 public:
  // `column` must carry its descriptor; decode_chunk() appends to it.
  ColumnChunkDecoder(Column* column, DecodeLimits limits);

  // Decodes one column chunk: `chunk` holds its bytes, which start at file offset
  // `chunk_offset` (used in messages); it must hold `num_rows` rows. Errors are causes
  // ("page at offset 1234: ..."), without file or column.
  Status decode_chunk(const ColumnChunkMeta& meta, std::span<const uint8_t> chunk,
                      int64_t chunk_offset, int64_t num_rows);
  // Completes the column after its last chunk (the closing list offset).
  void finish();
  // Reserves value storage for about `slots` slots (a hint; never required).
  void reserve(int64_t slots);

 private:
  Status decode_dictionary_page(const PageHeader& header, std::span<const uint8_t> body);
  // Returns the level entries the page held via *entries.
  Status decode_data_page(const PageHeader& header, std::span<const uint8_t> body,
                          int64_t* entries);
  Status decode_data_page_v2(const PageHeader& header, std::span<const uint8_t> body,
                             int64_t* entries);
  Status decode_levels(std::span<const uint8_t> bytes, int max_level, int64_t count,
                       std::vector<uint8_t>* levels, const char* what);
  // Turns `count` decoded level entries plus the page's value bytes into slots and values.
  Status assemble(int64_t count, Encoding encoding, std::span<const uint8_t> values);
  Status decode_values(Encoding encoding, std::span<const uint8_t> values, int64_t count);
  Status decode_dictionary_indices(std::span<const uint8_t> values, int64_t count);
  Status validate_utf8(int64_t first_value_slot);
  // Moves the `values` just appended to the value storage into the slots where
  // slot_valid_ is 1, starting at slot `base`; null slots get zero / empty values.
  void spread_values(int64_t base, int64_t values);
  void append_validity(int64_t slots, bool all_valid);

  Status check_byte_budget(size_t more) const;

  Column* column_;
  DecodeLimits limits_;
  int64_t entries_decoded_ = 0;
  Codec codec_ = Codec::kUncompressed;

  // Per chunk.
  Column dictionary_;
  std::vector<char> padded_dictionary_;  // dictionary bytes + 16 zero bytes
  bool has_dictionary_ = false;
  int64_t chunk_rows_ = 0;
  int64_t chunk_entries_ = 0;

  bool validity_materialized_ = false;
  bool list_validity_materialized_ = false;

  // Scratch, reused across pages.
  std::vector<uint8_t> page_buffer_;
  std::vector<uint8_t> def_levels_;
  std::vector<uint8_t> rep_levels_;
  std::vector<uint8_t> slot_valid_;
  std::vector<uint32_t> indices_;
  std::vector<int64_t> offsets_scratch_;
};

}  // namespace jp::io
