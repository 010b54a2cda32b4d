// Test-only construction of Parquet files page by page, for shapes our writer never produces
// (data pages v2, nulls, REQUIRED and legacy LIST layouts, other codecs and encodings) and
// for deliberately broken input. Uses the library's Thrift, RLE and codec encoders.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "jp/io/parquet_types.h"

namespace jp::io::testing {

// ---- schema ----
SchemaElement root_element(int32_t num_children);
SchemaElement leaf_element(std::string name, PhysicalType type, Repetition repetition,
                           std::optional<int32_t> converted_type = std::nullopt,
                           std::optional<int32_t> logical_type = std::nullopt);
SchemaElement group_element(std::string name, Repetition repetition, int32_t num_children,
                            std::optional<int32_t> converted_type = std::nullopt,
                            std::optional<int32_t> logical_type = std::nullopt);

// ---- value and level encodings ----
std::vector<uint8_t> plain_bools(const std::vector<uint8_t>& values);
std::vector<uint8_t> plain_int32s(const std::vector<int32_t>& values);
std::vector<uint8_t> plain_int64s(const std::vector<int64_t>& values);
std::vector<uint8_t> plain_floats(const std::vector<float>& values);
std::vector<uint8_t> plain_doubles(const std::vector<double>& values);
std::vector<uint8_t> plain_strings(const std::vector<std::string>& values);
// RLE / bit-packed hybrid runs, without a length prefix.
std::vector<uint8_t> rle_runs(const std::vector<uint32_t>& values, int bit_width);
// A v1 level section: u32 length + runs.
std::vector<uint8_t> level_section(const std::vector<uint32_t>& levels, int bit_width);
// Dictionary indices: bit width byte + runs.
std::vector<uint8_t> dictionary_indices(const std::vector<uint32_t>& indices, int bit_width);

std::vector<uint8_t> concat(std::initializer_list<std::vector<uint8_t>> parts);

// ---- pages ----
struct TestPage {
  PageHeader header;
  std::vector<uint8_t> body;  // as stored (compressed where the codec says so)
};

// A data page v1 whose body is `levels_and_values` (rep section, def section, values),
// compressed with `codec`.
TestPage data_page_v1(Codec codec, int32_t num_values, Encoding encoding,
                      const std::vector<uint8_t>& levels_and_values);
// A data page v2: levels stored uncompressed, values compressed when `compress_values`.
TestPage data_page_v2(Codec codec, int32_t num_values, int32_t num_nulls, int32_t num_rows,
                      Encoding encoding, const std::vector<uint8_t>& rep_levels,
                      const std::vector<uint8_t>& def_levels, const std::vector<uint8_t>& values,
                      bool compress_values = true);
TestPage dictionary_page(Codec codec, int32_t num_values, const std::vector<uint8_t>& plain);

// ---- files ----
class TestFileBuilder {
 public:
  explicit TestFileBuilder(std::vector<SchemaElement> schema);

  void begin_row_group(int64_t num_rows);
  // Appends the next column chunk of the current row group; num_values, offsets and sizes
  // follow from the pages.
  void add_chunk(PhysicalType type, std::vector<std::string> path, Codec codec,
                 const std::vector<TestPage>& pages);
  // Lets a test tamper with the metadata before finish().
  FileMetaData& metadata() { return metadata_; }
  std::vector<uint8_t> finish();

 private:
  FileMetaData metadata_;
  std::vector<uint8_t> data_;
};

}  // namespace jp::io::testing
