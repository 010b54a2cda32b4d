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
#include "jp/io/column.h"
#include "jp/io/parquet_types.h"

namespace jp::io {

class ParquetFile {
 public:
  // Reads the whole file into memory and parses the footer.
  static Expected<ParquetFile> open(const std::filesystem::path& path);
  // Parses a file held in memory; `name` is used in error messages.
  static Expected<ParquetFile> from_bytes(std::vector<uint8_t> bytes, std::string name);
  // Same, sharing a buffer the caller keeps (no copy).
  static Expected<ParquetFile> from_bytes(std::shared_ptr<const std::vector<uint8_t>> bytes,
                                          std::string name);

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

  // Size of the file in bytes.
  int64_t file_size() const { return static_cast<int64_t>(bytes_->size()); }

 private:
  struct ChunkRange {
    int64_t start = 0;
    int64_t size = 0;
  };
  // Where a column chunk's pages lie, checked against the data region of the file.
  Expected<ChunkRange> chunk_range(int row_group, int column_index) const;

  std::string name_;
  std::shared_ptr<const std::vector<uint8_t>> bytes_;
  std::shared_ptr<const FileMetaData> metadata_;
  std::vector<ColumnDescriptor> columns_;
  int64_t data_end_ = 0;  // offset of the footer: column chunks lie in [4, data_end_)
};

}  // namespace jp::io
