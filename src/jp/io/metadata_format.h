// Human-readable description of a Parquet file's metadata (what `jointpred parquet-meta`
// prints): created_by, version, num_rows, key-value metadata, the schema tree, then per row
// group and column chunk the codec, encodings, sizes and offsets, and every page header.
#pragma once

#include <string>

#include "jp/core/status.h"
#include "jp/io/parquet_reader.h"

namespace jp::io {

// Errors (a corrupt page header) name the file and the column.
Expected<std::string> format_metadata(const ParquetFile& file);

}  // namespace jp::io
