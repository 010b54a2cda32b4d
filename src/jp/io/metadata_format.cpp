#include "jp/io/metadata_format.h"

#include <string_view>

namespace jp::io {

namespace {

constexpr size_t kMaxShownValue = 80;

void append_schema_element(const SchemaElement& element, int depth, std::string* out) {
  out->append(static_cast<size_t>(2 * depth), ' ');
  out->append(element.name);
  if (element.num_children > 0) {
    out->append(" (group, ");
    out->append(std::to_string(element.num_children));
    out->append(" children)");
  } else if (element.type) {
    out->append(": ");
    out->append(to_string(*element.type));
    if (*element.type == PhysicalType::kFixedLenByteArray && element.type_length) {
      out->push_back('(');
      out->append(std::to_string(*element.type_length));
      out->push_back(')');
    }
  }
  if (element.repetition) {
    out->push_back(' ');
    out->append(to_string(*element.repetition));
  }
  if (element.converted_type) {
    out->append(" converted_type ");
    out->append(converted_type_name(*element.converted_type));
  }
  if (element.logical_type) {
    out->append(" logical_type ");
    out->append(logical_type_name(*element.logical_type));
  }
  out->push_back('\n');
}

// The schema is depth-first with child counts; the reader has already checked it is
// consistent, so this walk cannot run past the end.
size_t append_schema(const std::vector<SchemaElement>& schema, size_t index, int depth,
                     std::string* out) {
  const SchemaElement& element = schema[index];
  append_schema_element(element, depth, out);
  size_t next = index + 1;
  for (int32_t child = 0; child < element.num_children && next < schema.size(); ++child) {
    next = append_schema(schema, next, depth + 1, out);
  }
  return next;
}

std::string join(const std::vector<std::string>& parts, char separator) {
  std::string joined;
  for (const std::string& part : parts) {
    if (!joined.empty()) joined.push_back(separator);
    joined += part;
  }
  return joined;
}

bool is_printable(std::string_view text) {
  for (const char c : text) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return false;
  }
  return true;
}

}  // namespace

Expected<std::string> format_metadata(const ParquetFile& file) {
  const FileMetaData& metadata = file.metadata();
  std::string out;
  out += "file: " + file.name() + "\n";
  out += "created_by: " + metadata.created_by.value_or("(not set)") + "\n";
  out += "version: " + std::to_string(metadata.version) + "\n";
  out += "num_rows: " + std::to_string(metadata.num_rows) + "\n";
  out += "row_groups: " + std::to_string(metadata.row_groups.size()) + "\n";
  out += "key_value_metadata: " + std::to_string(metadata.key_value_metadata.size()) + " entries\n";
  for (const KeyValue& kv : metadata.key_value_metadata) {
    out += "  " + kv.key + ": ";
    if (!kv.value) {
      out += "(no value)";
    } else if (kv.value->size() <= kMaxShownValue && is_printable(*kv.value)) {
      out += *kv.value;
    } else {
      out += "(" + std::to_string(kv.value->size()) + " bytes)";
    }
    out += "\n";
  }
  out += "schema:\n";
  if (!metadata.schema.empty()) append_schema(metadata.schema, 0, 1, &out);

  const std::vector<ColumnDescriptor>& columns = file.columns();
  for (size_t group = 0; group < metadata.row_groups.size(); ++group) {
    const RowGroupMeta& row_group = metadata.row_groups[group];
    out += "row group " + std::to_string(group) + ": num_rows " +
           std::to_string(row_group.num_rows) + ", total_byte_size " +
           std::to_string(row_group.total_byte_size) + "\n";
    for (size_t column = 0; column < columns.size(); ++column) {
      const ColumnChunkMeta& meta = row_group.columns[columns[column].leaf_index];
      std::vector<std::string> encodings;
      for (const Encoding encoding : meta.encodings) {
        encodings.emplace_back(to_string(encoding));
      }
      out +=
          "  column " + join(meta.path_in_schema, '.') + ": " + std::string(to_string(meta.type)) +
          ", codec " + std::string(to_string(meta.codec)) + ", encodings " + join(encodings, ',') +
          ", num_values " + std::to_string(meta.num_values) + ", compressed " +
          std::to_string(meta.total_compressed_size) + ", uncompressed " +
          std::to_string(meta.total_uncompressed_size) + ", data_page_offset " +
          std::to_string(meta.data_page_offset) + ", dictionary_page_offset " +
          (meta.dictionary_page_offset ? std::to_string(*meta.dictionary_page_offset) : "-") + "\n";
      if (meta.statistics) {
        const Statistics& stats = *meta.statistics;
        out += "    statistics: null_count " +
               (stats.null_count ? std::to_string(*stats.null_count) : std::string("-")) +
               ", min/max " + (stats.min_value || stats.min ? "present" : "absent") + "\n";
      }
      Expected<std::vector<ParquetFile::PageInfo>> pages =
          file.page_infos(static_cast<int>(group), static_cast<int>(column));
      if (!pages) return Error{pages.error()};
      for (const ParquetFile::PageInfo& page : *pages) {
        out += "    page at " + std::to_string(page.offset) + ": " +
               std::string(to_string(page.type)) + ", header " + std::to_string(page.header_size) +
               ", compressed " + std::to_string(page.compressed_size) + ", uncompressed " +
               std::to_string(page.uncompressed_size);
        if (page.type != PageType::kIndexPage) {
          out += ", encoding " + std::string(to_string(page.encoding)) + ", num_values " +
                 std::to_string(page.num_values);
        }
        out += "\n";
      }
    }
  }
  return out;
}

}  // namespace jp::io
