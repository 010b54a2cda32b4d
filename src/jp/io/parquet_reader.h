// A Parquet reader (knows nothing of AV2). Reads file metadata (Thrift compact protocol),
// row groups, data pages v1 and v2, dictionary pages, PLAIN / dictionary / RLE-bit-packed
// hybrid encodings, definition and repetition levels (flat OPTIONAL columns and LISTs of
// primitives), codecs UNCOMPRESSED, SNAPPY, GZIP, ZSTD.
//
// Every failure (truncation, corrupt metadata, absurd sizes, unsupported features) is an
// Expected error naming the file and the cause; the reader never crashes, hangs or allocates
// more than the file's size justifies.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "jp/core/status.h"
#include "jp/io/parquet_types.h"

namespace jp::io {

// The decoded values of one leaf column over all row groups.
//
// Flat columns: one slot per row; `valid(row)` says whether the row is non-null. Values are
// stored densely for every slot (a null slot holds a zero / empty value), so `doubles()[row]`
// is the value of `row`.
// LIST columns: `list_offsets()` has num_rows + 1 entries; row r's elements are the slots
// [list_offsets[r], list_offsets[r+1]); `list_valid(r)` is false for a null list; element slots
// have their own validity (`valid(slot)`).
class Column {
 public:
  const ColumnDescriptor& descriptor() const { return descriptor_; }
  const std::string& name() const { return descriptor_.name; }
  PhysicalType type() const { return descriptor_.type; }
  int64_t num_slots() const { return num_slots_; }

  bool valid(int64_t slot) const { return validity_.empty() || validity_[slot] != 0; }
  int64_t null_count() const;

  // Typed access; calling the accessor of another physical type throws ContractError.
  std::span<const uint8_t> bools() const;    // BOOLEAN, 0/1
  std::span<const int32_t> int32s() const;   // INT32
  std::span<const int64_t> int64s() const;   // INT64
  std::span<const float> floats() const;     // FLOAT
  std::span<const double> doubles() const;   // DOUBLE
  // BYTE_ARRAY / FIXED_LEN_BYTE_ARRAY / INT96 (12 bytes): the bytes of one slot.
  std::string_view bytes(int64_t slot) const;

  // LIST columns only.
  std::span<const int64_t> list_offsets() const;
  bool list_valid(int64_t row) const;

  // Filled by the decoder.
  ColumnDescriptor descriptor_;
  int64_t num_slots_ = 0;
  std::vector<uint8_t> validity_;      // per slot; empty when no slot is null
  std::vector<uint8_t> bool_values_;
  std::vector<int32_t> int32_values_;
  std::vector<int64_t> int64_values_;
  std::vector<float> float_values_;
  std::vector<double> double_values_;
  std::vector<char> byte_data_;        // concatenated bytes of all slots
  std::vector<int64_t> byte_offsets_;  // num_slots + 1 offsets into byte_data_
  std::vector<int64_t> list_offsets_;  // LIST: num_rows + 1
  std::vector<uint8_t> list_validity_; // LIST: per row; empty when no list is null
};

class ParquetFile {
 public:
  // Reads the whole file into memory and parses the footer.
  static Expected<ParquetFile> open(const std::filesystem::path& path);
  // Parses a file held in memory; `name` is used in error messages.
  static Expected<ParquetFile> from_bytes(std::vector<uint8_t> bytes, std::string name);

  const std::string& name() const { return name_; }
  const FileMetaData& metadata() const { return *metadata_; }
  int64_t num_rows() const { return metadata_->num_rows; }
  const std::vector<ColumnDescriptor>& columns() const { return columns_; }
  // Index into columns() of the column with this top-level name, or -1.
  int find_column(std::string_view name) const;

  // Decodes one column (all row groups). Errors name the file and the column.
  Expected<Column> read_column(int column_index) const;
  Expected<Column> read_column(std::string_view name) const;

  // Every page header of one column chunk, in file order (for parquet-meta and tests).
  struct PageInfo {
    int64_t offset = 0;  // of the page header
    PageType type = PageType::kDataPage;
    int32_t uncompressed_size = 0;
    int32_t compressed_size = 0;
    int32_t header_size = 0;
    int32_t num_values = 0;
    Encoding encoding = Encoding::kPlain;
  };
  Expected<std::vector<PageInfo>> page_infos(int row_group, int column_index) const;

 private:
  std::string name_;
  std::shared_ptr<const std::vector<uint8_t>> bytes_;
  std::shared_ptr<const FileMetaData> metadata_;
  std::vector<ColumnDescriptor> columns_;
};

}  // namespace jp::io
