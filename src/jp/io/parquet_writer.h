// A Parquet writer for flat columns and LIST<double> columns, readable by standard readers
// (pyarrow / parquet-cpp conventions: 3-level LIST "list"/"element", OPTIONAL leaves,
// logicalType STRING on strings, statistics, created_by). Data page v1, PLAIN (optional
// dictionary), SNAPPY or uncompressed, one or more row groups.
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

struct WriterOptions {
  Codec codec = Codec::kSnappy;  // kSnappy or kUncompressed (kGzip, kZstd also work)
  bool dictionary = false;       // dictionary-encode columns (RLE_DICTIONARY indices; not bools)
  int64_t row_group_size = 1 << 20;  // rows per row group
  int64_t data_page_size = 1 << 20;  // target bytes of values per data page (pages split by rows)
  std::string created_by = "jointpred";
  std::vector<KeyValue> key_value_metadata;
};

class ParquetWriter {
 public:
  explicit ParquetWriter(WriterOptions options = {});

  // Columns are written in the order they are added; all must have the same number of rows
  // (checked when writing). Every leaf is OPTIONAL without nulls, like pandas/pyarrow output.
  void add_bool_column(std::string name, std::vector<uint8_t> values);
  void add_int64_column(std::string name, std::vector<int64_t> values);
  void add_int32_column(std::string name, std::vector<int32_t> values);
  void add_double_column(std::string name, std::vector<double> values);
  void add_string_column(std::string name, std::vector<std::string> values);
  // One list of doubles per row.
  void add_double_list_column(std::string name, std::vector<std::vector<double>> values);

  // Serialises the file. Errors (unequal column lengths, duplicate or empty names, invalid
  // UTF-8 in a string column, bad options) name the column and the cause.
  Expected<std::vector<uint8_t>> to_bytes() const;
  // Serialises and writes atomically (temporary file + rename).
  Status write(const std::filesystem::path& path) const;

 private:
  struct PendingColumn;
  WriterOptions options_;
  std::vector<std::shared_ptr<PendingColumn>> columns_;
};

}  // namespace jp::io
