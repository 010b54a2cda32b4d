#include "jp/io/parquet_metadata.h"

#include <string>
#include <string_view>

#include "jp/io/thrift_compact_reader.h"
#include "jp/io/thrift_compact_writer.h"

namespace jp::io {

namespace {

using Field = ThriftCompactReader::Field;

// Tracks which required fields of a struct were seen.
class RequiredFields {
 public:
  void seen(int id) { seen_ |= uint64_t{1} << id; }
  // Fails the reader naming the first missing field of `names` (indexed by field id).
  template <size_t N>
  void check(ThriftCompactReader& reader, const std::pair<int, const char*> (&fields)[N]) const {
    for (const auto& [id, name] : fields) {
      if ((seen_ & (uint64_t{1} << id)) == 0) {
        reader.fail_struct(std::string("missing required field '") + name + "'");
        return;
      }
    }
  }

 private:
  uint64_t seen_ = 0;
};

template <typename Enum>
Enum read_enum(ThriftCompactReader& reader, const Field& field, int32_t max_value,
               const char* what) {
  const int32_t value = reader.read_i32(field);
  if (reader.ok() && (value < 0 || value > max_value)) {
    reader.fail("invalid " + std::string(what) + " " + std::to_string(value));
  }
  return static_cast<Enum>(value);
}

// Codecs and encodings outside the known values are kept as they are; the column decoder
// reports them as unsupported only if a column actually needs them.
template <typename Enum>
Enum read_open_enum(ThriftCompactReader& reader, const Field& field) {
  return static_cast<Enum>(reader.read_i32(field));
}

int64_t read_non_negative_i64(ThriftCompactReader& reader, const Field& field, const char* what) {
  const int64_t value = reader.read_i64(field);
  if (reader.ok() && value < 0) {
    reader.fail(std::string(what) + " is negative (" + std::to_string(value) + ")");
  }
  return value;
}

int32_t read_non_negative_i32(ThriftCompactReader& reader, const Field& field, const char* what) {
  const int32_t value = reader.read_i32(field);
  if (reader.ok() && value < 0) {
    reader.fail(std::string(what) + " is negative (" + std::to_string(value) + ")");
  }
  return value;
}

// Reads the union's field id (the chosen member) and skips its contents.
int32_t read_union_id(ThriftCompactReader& reader) {
  int32_t id = 0;
  Field field;
  while (reader.next_field(&field)) {
    if (id == 0) id = field.id;
    reader.skip(field.type);
  }
  return id;
}

void parse_statistics(ThriftCompactReader& reader, Statistics* stats) {
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1:
        stats->max = std::string(reader.read_binary(field));
        break;
      case 2:
        stats->min = std::string(reader.read_binary(field));
        break;
      case 3:
        stats->null_count = reader.read_i64(field);
        break;
      case 4:
        stats->distinct_count = reader.read_i64(field);
        break;
      case 5:
        stats->max_value = std::string(reader.read_binary(field));
        break;
      case 6:
        stats->min_value = std::string(reader.read_binary(field));
        break;
      default:
        reader.skip(field.type);
    }
  }
}

void parse_schema_element(ThriftCompactReader& reader, SchemaElement* element) {
  RequiredFields required;
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1:
        element->type = read_enum<PhysicalType>(reader, field, 7, "physical type");
        break;
      case 2:
        element->type_length = reader.read_i32(field);
        break;
      case 3:
        element->repetition = read_enum<Repetition>(reader, field, 2, "repetition type");
        break;
      case 4:
        element->name = std::string(reader.read_binary(field));
        required.seen(4);
        break;
      case 5:
        element->num_children = read_non_negative_i32(reader, field, "num_children");
        break;
      case 6:
        element->converted_type = reader.read_i32(field);
        break;
      case 10:
        if (reader.enter_struct(field, "LogicalType")) {
          element->logical_type = read_union_id(reader);
          reader.end_struct();
        }
        break;
      default:
        reader.skip(field.type);
    }
  }
  required.check(reader, {{4, "name"}});
}

void parse_key_value(ThriftCompactReader& reader, KeyValue* kv) {
  RequiredFields required;
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1:
        kv->key = std::string(reader.read_binary(field));
        required.seen(1);
        break;
      case 2:
        kv->value = std::string(reader.read_binary(field));
        break;
      default:
        reader.skip(field.type);
    }
  }
  required.check(reader, {{1, "key"}});
}

void parse_column_meta(ThriftCompactReader& reader, ColumnChunkMeta* meta) {
  RequiredFields required;
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1:
        meta->type = read_enum<PhysicalType>(reader, field, 7, "physical type");
        required.seen(1);
        break;
      case 2: {
        const uint32_t size = reader.read_list(field, ThriftType::kI32);
        meta->encodings.clear();
        meta->encodings.reserve(size);
        for (uint32_t i = 0; i < size && reader.ok(); ++i) {
          meta->encodings.push_back(static_cast<Encoding>(reader.read_i32_value()));
        }
        required.seen(2);
        break;
      }
      case 3: {
        const uint32_t size = reader.read_list(field, ThriftType::kBinary);
        meta->path_in_schema.clear();
        meta->path_in_schema.reserve(size);
        for (uint32_t i = 0; i < size && reader.ok(); ++i) {
          meta->path_in_schema.emplace_back(reader.read_binary_value());
        }
        required.seen(3);
        break;
      }
      case 4:
        meta->codec = read_open_enum<Codec>(reader, field);
        required.seen(4);
        break;
      case 5:
        meta->num_values = read_non_negative_i64(reader, field, "num_values");
        required.seen(5);
        break;
      case 6:
        meta->total_uncompressed_size =
            read_non_negative_i64(reader, field, "total_uncompressed_size");
        required.seen(6);
        break;
      case 7:
        meta->total_compressed_size = read_non_negative_i64(reader, field, "total_compressed_size");
        required.seen(7);
        break;
      case 9:
        meta->data_page_offset = read_non_negative_i64(reader, field, "data_page_offset");
        required.seen(9);
        break;
      case 11:
        meta->dictionary_page_offset =
            read_non_negative_i64(reader, field, "dictionary_page_offset");
        break;
      case 12:
        if (reader.enter_struct(field, "Statistics")) {
          meta->statistics.emplace();
          parse_statistics(reader, &*meta->statistics);
          reader.end_struct();
        }
        break;
      default:
        reader.skip(field.type);
    }
  }
  required.check(reader, {{1, "type"},
                          {2, "encodings"},
                          {3, "path_in_schema"},
                          {4, "codec"},
                          {5, "num_values"},
                          {6, "total_uncompressed_size"},
                          {7, "total_compressed_size"},
                          {9, "data_page_offset"}});
}

void parse_column_chunk(ThriftCompactReader& reader, ColumnChunkMeta* meta) {
  bool has_meta = false;
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1:
        meta->file_path = std::string(reader.read_binary(field));
        break;
      case 2:
        meta->file_offset = reader.read_i64(field);
        break;
      case 3:
        if (reader.enter_struct(field, "ColumnMetaData")) {
          parse_column_meta(reader, meta);
          reader.end_struct();
          has_meta = true;
        }
        break;
      case 8:
      case 9:
        meta->encrypted = true;
        reader.skip(field.type);
        break;
      default:
        reader.skip(field.type);
    }
  }
  // Without meta_data (encrypted column metadata) nothing can be read; the column decoder
  // reports that, so only the absence without encryption is an error here.
  if (reader.ok() && !has_meta && !meta->encrypted) {
    reader.fail_struct("missing ColumnMetaData");
  }
}

void parse_row_group(ThriftCompactReader& reader, RowGroupMeta* group) {
  RequiredFields required;
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1: {
        const uint32_t size = reader.read_list(field, ThriftType::kStruct);
        group->columns.clear();
        group->columns.reserve(size);
        for (uint32_t i = 0; i < size && reader.ok(); ++i) {
          reader.begin_struct("ColumnChunk");
          parse_column_chunk(reader, &group->columns.emplace_back());
          reader.end_struct();
        }
        required.seen(1);
        break;
      }
      case 2:
        group->total_byte_size = reader.read_i64(field);
        required.seen(2);
        break;
      case 3:
        group->num_rows = read_non_negative_i64(reader, field, "num_rows");
        required.seen(3);
        break;
      case 5:
        group->file_offset = reader.read_i64(field);
        break;
      case 6:
        group->total_compressed_size = reader.read_i64(field);
        break;
      case 7:
        group->ordinal = reader.read_i16(field);
        break;
      default:
        reader.skip(field.type);
    }
  }
  required.check(reader, {{1, "columns"}, {2, "total_byte_size"}, {3, "num_rows"}});
}

void parse_file_metadata_struct(ThriftCompactReader& reader, FileMetaData* metadata) {
  RequiredFields required;
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1:
        metadata->version = reader.read_i32(field);
        required.seen(1);
        break;
      case 2: {
        const uint32_t size = reader.read_list(field, ThriftType::kStruct);
        metadata->schema.clear();
        metadata->schema.reserve(size);
        for (uint32_t i = 0; i < size && reader.ok(); ++i) {
          reader.begin_struct("SchemaElement");
          parse_schema_element(reader, &metadata->schema.emplace_back());
          reader.end_struct();
        }
        required.seen(2);
        break;
      }
      case 3:
        metadata->num_rows = read_non_negative_i64(reader, field, "num_rows");
        required.seen(3);
        break;
      case 4: {
        const uint32_t size = reader.read_list(field, ThriftType::kStruct);
        metadata->row_groups.clear();
        metadata->row_groups.reserve(size);
        for (uint32_t i = 0; i < size && reader.ok(); ++i) {
          reader.begin_struct("RowGroup");
          parse_row_group(reader, &metadata->row_groups.emplace_back());
          reader.end_struct();
        }
        required.seen(4);
        break;
      }
      case 5: {
        const uint32_t size = reader.read_list(field, ThriftType::kStruct);
        metadata->key_value_metadata.clear();
        metadata->key_value_metadata.reserve(size);
        for (uint32_t i = 0; i < size && reader.ok(); ++i) {
          reader.begin_struct("KeyValue");
          parse_key_value(reader, &metadata->key_value_metadata.emplace_back());
          reader.end_struct();
        }
        break;
      }
      case 6:
        metadata->created_by = std::string(reader.read_binary(field));
        break;
      case 7: {
        const uint32_t size = reader.read_list(field, ThriftType::kStruct);
        metadata->column_orders.clear();
        metadata->column_orders.reserve(size);
        for (uint32_t i = 0; i < size && reader.ok(); ++i) {
          reader.begin_struct("ColumnOrder");
          metadata->column_orders.push_back(read_union_id(reader));
          reader.end_struct();
        }
        break;
      }
      case 8:
      case 9:
        reader.fail("encrypted files are not supported");
        break;
      default:
        reader.skip(field.type);
    }
  }
  required.check(reader, {{1, "version"}, {2, "schema"}, {3, "num_rows"}, {4, "row_groups"}});
}

void parse_data_page_header(ThriftCompactReader& reader, DataPageHeader* header) {
  RequiredFields required;
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1:
        header->num_values = read_non_negative_i32(reader, field, "num_values");
        required.seen(1);
        break;
      case 2:
        header->encoding = read_open_enum<Encoding>(reader, field);
        required.seen(2);
        break;
      case 3:
        header->definition_level_encoding = read_open_enum<Encoding>(reader, field);
        required.seen(3);
        break;
      case 4:
        header->repetition_level_encoding = read_open_enum<Encoding>(reader, field);
        required.seen(4);
        break;
      default:
        reader.skip(field.type);
    }
  }
  required.check(reader, {{1, "num_values"},
                          {2, "encoding"},
                          {3, "definition_level_encoding"},
                          {4, "repetition_level_encoding"}});
}

void parse_dictionary_page_header(ThriftCompactReader& reader, DictionaryPageHeader* header) {
  RequiredFields required;
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1:
        header->num_values = read_non_negative_i32(reader, field, "num_values");
        required.seen(1);
        break;
      case 2:
        header->encoding = read_open_enum<Encoding>(reader, field);
        required.seen(2);
        break;
      case 3:
        header->is_sorted = reader.read_bool(field);
        break;
      default:
        reader.skip(field.type);
    }
  }
  required.check(reader, {{1, "num_values"}, {2, "encoding"}});
}

void parse_data_page_header_v2(ThriftCompactReader& reader, DataPageHeaderV2* header) {
  RequiredFields required;
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1:
        header->num_values = read_non_negative_i32(reader, field, "num_values");
        required.seen(1);
        break;
      case 2:
        header->num_nulls = read_non_negative_i32(reader, field, "num_nulls");
        required.seen(2);
        break;
      case 3:
        header->num_rows = read_non_negative_i32(reader, field, "num_rows");
        required.seen(3);
        break;
      case 4:
        header->encoding = read_open_enum<Encoding>(reader, field);
        required.seen(4);
        break;
      case 5:
        header->definition_levels_byte_length =
            read_non_negative_i32(reader, field, "definition_levels_byte_length");
        required.seen(5);
        break;
      case 6:
        header->repetition_levels_byte_length =
            read_non_negative_i32(reader, field, "repetition_levels_byte_length");
        required.seen(6);
        break;
      case 7:
        header->is_compressed = reader.read_bool(field);
        break;
      default:
        reader.skip(field.type);
    }
  }
  required.check(reader, {{1, "num_values"},
                          {2, "num_nulls"},
                          {3, "num_rows"},
                          {4, "encoding"},
                          {5, "definition_levels_byte_length"},
                          {6, "repetition_levels_byte_length"}});
}

void parse_page_header_struct(ThriftCompactReader& reader, PageHeader* header) {
  RequiredFields required;
  Field field;
  while (reader.next_field(&field)) {
    switch (field.id) {
      case 1:
        header->type = read_open_enum<PageType>(reader, field);
        required.seen(1);
        break;
      case 2:
        header->uncompressed_page_size =
            read_non_negative_i32(reader, field, "uncompressed_page_size");
        required.seen(2);
        break;
      case 3:
        header->compressed_page_size = read_non_negative_i32(reader, field, "compressed_page_size");
        required.seen(3);
        break;
      case 4:
        header->crc = reader.read_i32(field);
        break;
      case 5:
        if (reader.enter_struct(field, "DataPageHeader")) {
          header->data_page.emplace();
          parse_data_page_header(reader, &*header->data_page);
          reader.end_struct();
        }
        break;
      case 7:
        if (reader.enter_struct(field, "DictionaryPageHeader")) {
          header->dictionary_page.emplace();
          parse_dictionary_page_header(reader, &*header->dictionary_page);
          reader.end_struct();
        }
        break;
      case 8:
        if (reader.enter_struct(field, "DataPageHeaderV2")) {
          header->data_page_v2.emplace();
          parse_data_page_header_v2(reader, &*header->data_page_v2);
          reader.end_struct();
        }
        break;
      default:
        reader.skip(field.type);
    }
  }
  required.check(reader, {{1, "type"}, {2, "uncompressed_page_size"}, {3, "compressed_page_size"}});
}

// ---- serialisation ----

void write_statistics(ThriftCompactWriter& writer, int16_t id, const Statistics& stats) {
  writer.field_struct_begin(id);
  if (stats.max) writer.field_binary(1, *stats.max);
  if (stats.min) writer.field_binary(2, *stats.min);
  if (stats.null_count) writer.field_i64(3, *stats.null_count);
  if (stats.distinct_count) writer.field_i64(4, *stats.distinct_count);
  if (stats.max_value) writer.field_binary(5, *stats.max_value);
  if (stats.min_value) writer.field_binary(6, *stats.min_value);
  writer.end_struct();
}

void write_key_values(ThriftCompactWriter& writer, int16_t id,
                      const std::vector<KeyValue>& key_values) {
  writer.field_list_begin(id, ThriftType::kStruct, static_cast<uint32_t>(key_values.size()));
  for (const KeyValue& kv : key_values) {
    writer.begin_struct();
    writer.field_binary(1, kv.key);
    if (kv.value) writer.field_binary(2, *kv.value);
    writer.end_struct();
  }
}

void write_column_chunk(ThriftCompactWriter& writer, const ColumnChunkMeta& meta) {
  writer.begin_struct();
  if (meta.file_path) writer.field_binary(1, *meta.file_path);
  writer.field_i64(2, meta.file_offset);
  writer.field_struct_begin(3);
  writer.field_i32(1, static_cast<int32_t>(meta.type));
  writer.field_list_begin(2, ThriftType::kI32, static_cast<uint32_t>(meta.encodings.size()));
  for (const Encoding encoding : meta.encodings) {
    writer.i32_value(static_cast<int32_t>(encoding));
  }
  writer.field_list_begin(3, ThriftType::kBinary,
                          static_cast<uint32_t>(meta.path_in_schema.size()));
  for (const std::string& part : meta.path_in_schema) writer.binary_value(part);
  writer.field_i32(4, static_cast<int32_t>(meta.codec));
  writer.field_i64(5, meta.num_values);
  writer.field_i64(6, meta.total_uncompressed_size);
  writer.field_i64(7, meta.total_compressed_size);
  writer.field_i64(9, meta.data_page_offset);
  if (meta.dictionary_page_offset) writer.field_i64(11, *meta.dictionary_page_offset);
  if (meta.statistics) write_statistics(writer, 12, *meta.statistics);
  writer.end_struct();
  writer.end_struct();
}

}  // namespace

Expected<FileMetaData> parse_file_metadata(std::span<const uint8_t> bytes) {
  ThriftCompactReader reader(bytes);
  FileMetaData metadata;
  reader.begin_struct("FileMetaData");
  parse_file_metadata_struct(reader, &metadata);
  reader.end_struct();
  if (!reader.ok()) return Error{"invalid file metadata: " + reader.error()};
  return metadata;
}

Expected<PageHeader> parse_page_header(std::span<const uint8_t> bytes, size_t* header_size) {
  ThriftCompactReader reader(bytes);
  PageHeader header;
  reader.begin_struct("PageHeader");
  parse_page_header_struct(reader, &header);
  reader.end_struct();
  if (!reader.ok()) return Error{"invalid page header: " + reader.error()};
  *header_size = reader.position();
  return header;
}

void serialize_file_metadata(const FileMetaData& metadata, std::vector<uint8_t>* out) {
  ThriftCompactWriter writer;
  writer.begin_struct();
  writer.field_i32(1, metadata.version);
  writer.field_list_begin(2, ThriftType::kStruct, static_cast<uint32_t>(metadata.schema.size()));
  for (const SchemaElement& element : metadata.schema) {
    writer.begin_struct();
    if (element.type) writer.field_i32(1, static_cast<int32_t>(*element.type));
    if (element.type_length) writer.field_i32(2, *element.type_length);
    if (element.repetition) writer.field_i32(3, static_cast<int32_t>(*element.repetition));
    writer.field_binary(4, element.name);
    if (element.num_children > 0) writer.field_i32(5, element.num_children);
    if (element.converted_type) writer.field_i32(6, *element.converted_type);
    if (element.logical_type) {
      // Only parameterless logical types (STRING, LIST, ...) are written: an empty member.
      writer.field_struct_begin(10);
      writer.field_struct_begin(static_cast<int16_t>(*element.logical_type));
      writer.end_struct();
      writer.end_struct();
    }
    writer.end_struct();
  }
  writer.field_i64(3, metadata.num_rows);
  writer.field_list_begin(4, ThriftType::kStruct,
                          static_cast<uint32_t>(metadata.row_groups.size()));
  for (const RowGroupMeta& group : metadata.row_groups) {
    writer.begin_struct();
    writer.field_list_begin(1, ThriftType::kStruct, static_cast<uint32_t>(group.columns.size()));
    for (const ColumnChunkMeta& column : group.columns) write_column_chunk(writer, column);
    writer.field_i64(2, group.total_byte_size);
    writer.field_i64(3, group.num_rows);
    if (group.file_offset) writer.field_i64(5, *group.file_offset);
    if (group.total_compressed_size) writer.field_i64(6, *group.total_compressed_size);
    if (group.ordinal) writer.field_i16(7, *group.ordinal);
    writer.end_struct();
  }
  if (!metadata.key_value_metadata.empty()) {
    write_key_values(writer, 5, metadata.key_value_metadata);
  }
  if (metadata.created_by) writer.field_binary(6, *metadata.created_by);
  if (!metadata.column_orders.empty()) {
    writer.field_list_begin(7, ThriftType::kStruct,
                            static_cast<uint32_t>(metadata.column_orders.size()));
    for (const int32_t order : metadata.column_orders) {
      writer.begin_struct();
      writer.field_struct_begin(static_cast<int16_t>(order));
      writer.end_struct();
      writer.end_struct();
    }
  }
  writer.end_struct();
  const std::vector<uint8_t>& bytes = writer.bytes();
  out->insert(out->end(), bytes.begin(), bytes.end());
}

void serialize_page_header(const PageHeader& header, std::vector<uint8_t>* out) {
  ThriftCompactWriter writer;
  writer.begin_struct();
  writer.field_i32(1, static_cast<int32_t>(header.type));
  writer.field_i32(2, header.uncompressed_page_size);
  writer.field_i32(3, header.compressed_page_size);
  if (header.crc) writer.field_i32(4, *header.crc);
  if (header.data_page) {
    const DataPageHeader& page = *header.data_page;
    writer.field_struct_begin(5);
    writer.field_i32(1, page.num_values);
    writer.field_i32(2, static_cast<int32_t>(page.encoding));
    writer.field_i32(3, static_cast<int32_t>(page.definition_level_encoding));
    writer.field_i32(4, static_cast<int32_t>(page.repetition_level_encoding));
    if (header.statistics) write_statistics(writer, 5, *header.statistics);
    writer.end_struct();
  }
  if (header.dictionary_page) {
    const DictionaryPageHeader& page = *header.dictionary_page;
    writer.field_struct_begin(7);
    writer.field_i32(1, page.num_values);
    writer.field_i32(2, static_cast<int32_t>(page.encoding));
    writer.field_bool(3, page.is_sorted);
    writer.end_struct();
  }
  if (header.data_page_v2) {
    const DataPageHeaderV2& page = *header.data_page_v2;
    writer.field_struct_begin(8);
    writer.field_i32(1, page.num_values);
    writer.field_i32(2, page.num_nulls);
    writer.field_i32(3, page.num_rows);
    writer.field_i32(4, static_cast<int32_t>(page.encoding));
    writer.field_i32(5, page.definition_levels_byte_length);
    writer.field_i32(6, page.repetition_levels_byte_length);
    writer.field_bool(7, page.is_compressed);
    if (header.statistics) write_statistics(writer, 8, *header.statistics);
    writer.end_struct();
  }
  writer.end_struct();
  const std::vector<uint8_t>& bytes = writer.bytes();
  out->insert(out->end(), bytes.begin(), bytes.end());
}

}  // namespace jp::io
