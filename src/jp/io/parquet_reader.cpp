#include "jp/io/parquet_reader.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <utility>

#include "jp/core/check.h"
#include "jp/core/file_util.h"
#include "jp/io/byte_util.h"
#include "jp/io/column_chunk_decoder.h"
#include "jp/io/message_text.h"
#include "jp/io/parquet_metadata.h"

namespace jp::io {

namespace {

constexpr size_t kMagicSize = 4;
constexpr size_t kFooterTailSize = 8;  // footer length (u32 LE) + magic
// Limits on one column's decoded size relative to the file (see DecodeLimits): generous for
// real data (an AV2 scenario decodes to about 0.02 entries per file byte), yet a few hostile
// bytes cannot ask for gigabytes.
constexpr int64_t kMinEntryLimit = int64_t{1} << 20;
constexpr int64_t kEntriesPerFileByte = 256;
constexpr int64_t kMinByteLimit = int64_t{64} << 20;
constexpr int64_t kBytesPerFileByte = 256;
constexpr int kMaxSchemaDepth = 64;

std::string join_path(const std::vector<std::string>& path) {
  std::string joined;
  for (const std::string& part : path) {
    if (!joined.empty()) joined += '.';
    joined += part;
  }
  return joined;
}

bool is_list_annotated(const SchemaElement& element) {
  return element.converted_type == kConvertedList || element.logical_type == kLogicalList;
}

bool is_map_annotated(const SchemaElement& element) {
  return element.converted_type == 1 || element.converted_type == 2 || element.logical_type == 2;
}

Repetition repetition_of(const SchemaElement& element) {
  return element.repetition.value_or(Repetition::kRequired);
}

// Flattens the schema into leaf descriptors and classifies each top-level field: a flat
// primitive, a LIST of primitives (3-level, legacy 2-level, or a bare repeated primitive),
// or something the reader cannot assemble (kept, with the reason, so that read_column can
// say why).
class SchemaWalker {
 public:
  explicit SchemaWalker(const std::vector<SchemaElement>& schema) : schema_(schema) {}

  Expected<std::vector<ColumnDescriptor>> run() {
    if (schema_.empty()) return Error{"invalid schema: no elements"};
    const SchemaElement& root = schema_[0];
    next_ = 1;
    for (int32_t child = 0; child < root.num_children; ++child) {
      if (next_ >= schema_.size()) return Error{"invalid schema: ends inside the root"};
      const size_t top = next_++;
      const size_t first_leaf = leaves_.size();
      Status status = walk(top, 1, {}, 0, 0);
      if (!status) return Error{"invalid schema: " + status.message()};
      classify(top, first_leaf);
    }
    if (next_ != schema_.size()) {
      return Error{"invalid schema: " + std::to_string(schema_.size() - next_) +
                   " elements outside the root's children"};
    }
    for (size_t i = 0; i < leaves_.size(); ++i) leaves_[i].leaf_index = static_cast<int>(i);
    return std::move(leaves_);
  }

 private:
  Status walk(size_t index, int depth, std::vector<std::string> path, int def, int rep) {
    const SchemaElement& element = schema_[index];
    const Repetition repetition = repetition_of(element);
    if (repetition != Repetition::kRequired) ++def;
    if (repetition == Repetition::kRepeated) ++rep;
    path.push_back(element.name);
    if (element.num_children > 0) {
      if (depth >= kMaxSchemaDepth) return Status::error("nested too deeply");
      for (int32_t child = 0; child < element.num_children; ++child) {
        if (next_ >= schema_.size()) {
          return Status::error("ends inside group '" + printable(element.name) + "'");
        }
        Status status = walk(next_++, depth + 1, path, def, rep);
        if (!status) return status;
      }
      return Status::ok();
    }
    if (!element.type) {
      return Status::error("element '" + printable(element.name) +
                           "' has neither a type nor children");
    }
    ColumnDescriptor& leaf = leaves_.emplace_back();
    leaf.path = std::move(path);
    leaf.type = *element.type;
    leaf.type_length = element.type_length.value_or(0);
    leaf.max_definition_level = static_cast<int16_t>(def);
    leaf.max_repetition_level = static_cast<int16_t>(rep);
    leaf.converted_type = element.converted_type;
    leaf.is_utf8 =
        leaf.type == PhysicalType::kByteArray &&
        (element.converted_type == kConvertedUtf8 || element.logical_type == kLogicalString);
    return Status::ok();
  }

  void classify(size_t top, size_t first_leaf) {
    const SchemaElement& field = schema_[top];
    const std::string reason = list_shape_error(top);
    for (size_t i = first_leaf; i < leaves_.size(); ++i) {
      ColumnDescriptor& leaf = leaves_[i];
      if (field.num_children == 0) {
        leaf.name = field.name;
        if (repetition_of(field) == Repetition::kRepeated) {
          // A bare repeated primitive: a list of required elements that is never null.
          leaf.is_list = true;
          leaf.repeated_definition_level = 1;
        }
      } else if (reason.empty()) {
        leaf.name = field.name;
        leaf.is_list = true;
        leaf.repeated_definition_level =
            static_cast<int16_t>((repetition_of(field) == Repetition::kRequired ? 0 : 1) + 1);
      } else {
        leaf.name = join_path(leaf.path);
        leaf.unsupported = reason;
      }
    }
  }

  // Empty when the group at `top` is a LIST of primitives the reader assembles.
  std::string list_shape_error(size_t top) const {
    const SchemaElement& field = schema_[top];
    if (field.num_children == 0) return "";
    if (is_map_annotated(field)) return "MAP columns are not supported";
    if (!is_list_annotated(field)) return "nested struct columns are not supported";
    if (repetition_of(field) == Repetition::kRepeated || field.num_children != 1) {
      return "this LIST layout is not supported";
    }
    const SchemaElement& repeated = schema_[top + 1];
    if (repetition_of(repeated) != Repetition::kRepeated) {
      return "LIST without a repeated child is not supported";
    }
    if (repeated.num_children == 0) return "";  // legacy 2-level: repeated primitive
    if (repeated.num_children != 1) return "LIST of structs is not supported";
    const SchemaElement& element = schema_[top + 2];
    if (element.num_children != 0) return "nested LIST / struct elements are not supported";
    if (repetition_of(element) == Repetition::kRepeated) {
      return "this LIST layout is not supported";
    }
    return "";
  }

  const std::vector<SchemaElement>& schema_;
  size_t next_ = 0;
  std::vector<ColumnDescriptor> leaves_;
};

}  // namespace

Expected<ParquetFile> ParquetFile::open(const std::filesystem::path& path) {
  Expected<std::vector<uint8_t>> bytes = read_file_bytes(path);
  if (!bytes) return Error{bytes.error()};
  return from_bytes(std::move(bytes).value(), path.string());
}

Expected<ParquetFile> ParquetFile::from_bytes(std::vector<uint8_t> bytes, std::string name) {
  return from_bytes(std::make_shared<const std::vector<uint8_t>>(std::move(bytes)),
                    std::move(name));
}

Expected<ParquetFile> ParquetFile::from_bytes(std::shared_ptr<const std::vector<uint8_t>> bytes,
                                              std::string name) {
  JP_CHECK(bytes != nullptr, "ParquetFile::from_bytes: null buffer");
  const auto fail = [&name](const std::string& cause) { return Error{name + ": " + cause}; };
  const std::vector<uint8_t>& data = *bytes;
  const size_t size = data.size();
  if (size < kMagicSize + kFooterTailSize) {
    return fail("not a Parquet file (" + std::to_string(size) + " bytes, too small)");
  }
  if (std::memcmp(data.data() + size - kMagicSize, "PARE", kMagicSize) == 0) {
    return fail("encrypted Parquet files (PARE footer) are not supported");
  }
  if (std::memcmp(data.data(), "PAR1", kMagicSize) != 0 ||
      std::memcmp(data.data() + size - kMagicSize, "PAR1", kMagicSize) != 0) {
    return fail("not a Parquet file (missing PAR1 magic)");
  }
  const uint32_t footer_length = load_le<uint32_t>(data.data() + size - kFooterTailSize);
  if (footer_length > size - kMagicSize - kFooterTailSize) {
    return fail("footer length " + std::to_string(footer_length) + " larger than the file (" +
                std::to_string(size) + " bytes)");
  }
  const size_t footer_start = size - kFooterTailSize - footer_length;
  Expected<FileMetaData> metadata =
      parse_file_metadata(std::span<const uint8_t>(data).subspan(footer_start, footer_length));
  if (!metadata) return fail(metadata.error());
  Expected<std::vector<ColumnDescriptor>> columns = SchemaWalker(metadata->schema).run();
  if (!columns) return fail(columns.error());

  int64_t rows = 0;
  for (size_t group = 0; group < metadata->row_groups.size(); ++group) {
    const RowGroupMeta& row_group = metadata->row_groups[group];
    if (row_group.columns.size() != columns->size()) {
      return fail("row group " + std::to_string(group) + " has " +
                  std::to_string(row_group.columns.size()) + " column chunks, the schema " +
                  std::to_string(columns->size()) + " leaf columns");
    }
    if (row_group.num_rows > std::numeric_limits<int64_t>::max() - rows) {
      return fail("row counts overflow");
    }
    rows += row_group.num_rows;
  }
  if (rows != metadata->num_rows) {
    return fail("num_rows " + std::to_string(metadata->num_rows) + " but the row groups hold " +
                std::to_string(rows));
  }

  ParquetFile file;
  file.name_ = std::move(name);
  file.bytes_ = std::move(bytes);
  file.metadata_ = std::make_shared<const FileMetaData>(std::move(metadata).value());
  file.columns_ = std::move(columns).value();
  file.data_end_ = static_cast<int64_t>(footer_start);
  return file;
}

int ParquetFile::find_column(std::string_view name) const {
  for (size_t i = 0; i < columns_.size(); ++i) {
    if (columns_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

Expected<Column> ParquetFile::read_column(std::string_view name) const {
  const int index = find_column(name);
  if (index >= 0) return read_column(index);
  for (const ColumnDescriptor& column : columns_) {
    if (!column.path.empty() && column.path[0] == name && !column.unsupported.empty()) {
      return Error{name_ + ": column '" + printable(column.name) + "': " + column.unsupported};
    }
  }
  return Error{name_ + ": no column '" + printable(name) + "'"};
}

Expected<ParquetFile::ChunkRange> ParquetFile::chunk_range(int row_group, int column_index) const {
  const ColumnChunkMeta& meta =
      metadata_->row_groups[row_group].columns[columns_[column_index].leaf_index];
  if (meta.file_path) {
    return Error{"column chunk stored in another file ('" + printable(*meta.file_path) +
                 "') is not supported"};
  }
  if (meta.encrypted) return Error{"encrypted columns are not supported"};
  // The chunk starts at its dictionary page when there is one, else at its first data page;
  // ColumnChunk.file_offset is not used (writers put the chunk's end there).
  int64_t start = meta.data_page_offset;
  if (meta.dictionary_page_offset && *meta.dictionary_page_offset > 0 &&
      *meta.dictionary_page_offset < start) {
    start = *meta.dictionary_page_offset;
  }
  const int64_t size = meta.total_compressed_size;
  if (start < static_cast<int64_t>(kMagicSize) || start > data_end_ || size > data_end_ - start) {
    return Error{"column chunk at offset " + std::to_string(start) + " of " + std::to_string(size) +
                 " bytes lies outside the data region [4, " + std::to_string(data_end_) + ")"};
  }
  return ChunkRange{start, size};
}

Expected<Column> ParquetFile::read_column(int column_index) const {
  JP_CHECK(column_index >= 0 && static_cast<size_t>(column_index) < columns_.size(),
           "column index ", column_index, " out of range [0, ", columns_.size(), ")");
  const ColumnDescriptor& descriptor = columns_[column_index];
  const std::string prefix = name_ + ": column '" + printable(descriptor.name) + "': ";
  if (!descriptor.unsupported.empty()) return Error{prefix + descriptor.unsupported};

  const int64_t file_size = static_cast<int64_t>(bytes_->size());
  DecodeLimits limits;
  limits.max_entries = std::max(kMinEntryLimit, kEntriesPerFileByte * file_size);
  limits.max_bytes = std::max(kMinByteLimit, kBytesPerFileByte * file_size);

  Column column;
  column.descriptor_ = descriptor;
  ColumnChunkDecoder decoder(&column, limits);
  // Reservation is a hint, capped by what the chunk's bytes could plausibly hold.
  int64_t hint = 0;
  for (const RowGroupMeta& row_group : metadata_->row_groups) {
    const ColumnChunkMeta& meta = row_group.columns[descriptor.leaf_index];
    hint += std::min(meta.num_values,
                     std::min<int64_t>(meta.total_compressed_size, data_end_) * 16 + 1024);
  }
  decoder.reserve(std::min(hint, limits.max_entries));

  const size_t groups = metadata_->row_groups.size();
  for (size_t group = 0; group < groups; ++group) {
    const std::string where = groups > 1 ? "row group " + std::to_string(group) + ": " : "";
    Expected<ChunkRange> range = chunk_range(static_cast<int>(group), column_index);
    if (!range) return Error{prefix + where + range.error()};
    const RowGroupMeta& row_group = metadata_->row_groups[group];
    const ColumnChunkMeta& meta = row_group.columns[descriptor.leaf_index];
    if (meta.path_in_schema != descriptor.path) {
      return Error{prefix + where + "column chunk path '" + printable_path(meta.path_in_schema) +
                   "' does not match the schema's '" + printable_path(descriptor.path) + "'"};
    }
    const std::span<const uint8_t> chunk(bytes_->data() + range->start,
                                         static_cast<size_t>(range->size));
    Status status = decoder.decode_chunk(meta, chunk, range->start, row_group.num_rows);
    if (!status) return Error{prefix + where + status.message()};
  }
  decoder.finish();
  return column;
}

Expected<std::vector<ParquetFile::PageInfo>> ParquetFile::page_infos(int row_group,
                                                                     int column_index) const {
  JP_CHECK(row_group >= 0 && static_cast<size_t>(row_group) < metadata_->row_groups.size(),
           "row group ", row_group, " out of range");
  JP_CHECK(column_index >= 0 && static_cast<size_t>(column_index) < columns_.size(),
           "column index ", column_index, " out of range");
  const ColumnDescriptor& descriptor = columns_[column_index];
  const std::string prefix = name_ + ": column '" + printable(descriptor.name) + "': ";
  Expected<ChunkRange> range = chunk_range(row_group, column_index);
  if (!range) return Error{prefix + range.error()};
  const ColumnChunkMeta& meta = metadata_->row_groups[row_group].columns[descriptor.leaf_index];
  const std::span<const uint8_t> chunk(bytes_->data() + range->start,
                                       static_cast<size_t>(range->size));
  std::vector<PageInfo> pages;
  int64_t values = 0;
  size_t pos = 0;
  while (values < meta.num_values && pos < chunk.size()) {
    size_t header_size = 0;
    Expected<PageHeader> header = parse_page_header(chunk.subspan(pos), &header_size);
    const int64_t offset = range->start + static_cast<int64_t>(pos);
    if (!header) {
      return Error{prefix + "page at offset " + std::to_string(offset) + ": " + header.error()};
    }
    PageInfo& info = pages.emplace_back();
    info.offset = offset;
    info.type = header->type;
    info.uncompressed_size = header->uncompressed_page_size;
    info.compressed_size = header->compressed_page_size;
    info.header_size = static_cast<int32_t>(header_size);
    if (header->data_page) {
      info.num_values = header->data_page->num_values;
      info.encoding = header->data_page->encoding;
      values += info.num_values;
    } else if (header->data_page_v2) {
      info.num_values = header->data_page_v2->num_values;
      info.encoding = header->data_page_v2->encoding;
      values += info.num_values;
    } else if (header->dictionary_page) {
      info.num_values = header->dictionary_page->num_values;
      info.encoding = header->dictionary_page->encoding;
    }
    const size_t next = pos + header_size + static_cast<size_t>(header->compressed_page_size);
    if (next > chunk.size()) {
      return Error{prefix + "page at offset " + std::to_string(offset) +
                   ": page runs past the end of the column chunk"};
    }
    pos = next;
  }
  return pages;
}

}  // namespace jp::io
