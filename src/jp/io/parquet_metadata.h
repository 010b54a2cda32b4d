// Thrift (compact protocol) serialisation of Parquet's FileMetaData and PageHeader.
//
// The parser is strict about what it uses (required fields present, wire types as the spec
// says, enum values in range) and skips every field it does not know. Unsupported features
// it can see here (encrypted footers or columns) are errors. Messages are causes without
// file context: "invalid file metadata: ColumnMetaData field 5: varint runs past the end".
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "jp/core/status.h"
#include "jp/io/parquet_types.h"

namespace jp::io {

Expected<FileMetaData> parse_file_metadata(std::span<const uint8_t> bytes);

// Parses the page header at the start of `bytes`; *header_size receives its encoded length.
Expected<PageHeader> parse_page_header(std::span<const uint8_t> bytes, size_t* header_size);

void serialize_file_metadata(const FileMetaData& metadata, std::vector<uint8_t>* out);
void serialize_page_header(const PageHeader& header, std::vector<uint8_t>* out);

}  // namespace jp::io
