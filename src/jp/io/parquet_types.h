// Parquet data model shared by the reader and the writer (Apache Parquet format spec,
// parquet.thrift). Only what jointpred reads and writes; the enum values are the spec's.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace jp::io {

enum class PhysicalType : int32_t {
  kBoolean = 0,
  kInt32 = 1,
  kInt64 = 2,
  kInt96 = 3,
  kFloat = 4,
  kDouble = 5,
  kByteArray = 6,
  kFixedLenByteArray = 7,
};

enum class Repetition : int32_t { kRequired = 0, kOptional = 1, kRepeated = 2 };

// Codec and Encoding may hold values outside the enumerators (read from a file as they are):
// the reader reports them as unsupported when a column needs them.
enum class Codec : int32_t {
  kUncompressed = 0,
  kSnappy = 1,
  kGzip = 2,
  kLzo = 3,
  kBrotli = 4,
  kLz4 = 5,
  kZstd = 6,
  kLz4Raw = 7,
};

enum class Encoding : int32_t {
  kPlain = 0,
  kPlainDictionary = 2,
  kRle = 3,
  kBitPacked = 4,
  kDeltaBinaryPacked = 5,
  kDeltaLengthByteArray = 6,
  kDeltaByteArray = 7,
  kRleDictionary = 8,
  kByteStreamSplit = 9,
};

enum class PageType : int32_t {
  kDataPage = 0,
  kIndexPage = 1,
  kDictionaryPage = 2,
  kDataPageV2 = 3,
};

// ConvertedType values jointpred interprets (parquet.thrift ConvertedType).
inline constexpr int32_t kConvertedUtf8 = 0;
inline constexpr int32_t kConvertedList = 3;
// LogicalType union field ids jointpred interprets.
inline constexpr int32_t kLogicalString = 1;
inline constexpr int32_t kLogicalList = 3;

// Names as the spec spells them ("INT64", "OPTIONAL", "SNAPPY", ...); "UNKNOWN" otherwise.
std::string_view to_string(PhysicalType type);
std::string_view to_string(Repetition repetition);
std::string_view to_string(Codec codec);
std::string_view to_string(Encoding encoding);
std::string_view to_string(PageType type);
// ConvertedType enum value and LogicalType union field id, by name ("UTF8", "STRING", ...).
std::string_view converted_type_name(int32_t converted_type);
std::string_view logical_type_name(int32_t logical_type);

// One node of the flattened schema tree (SchemaElement).
struct SchemaElement {
  std::string name;
  std::optional<PhysicalType> type;    // leaves only
  std::optional<int32_t> type_length;  // FIXED_LEN_BYTE_ARRAY (fastparquet sets it elsewhere)
  std::optional<Repetition> repetition;
  int32_t num_children = 0;               // groups only
  std::optional<int32_t> converted_type;  // ConvertedType enum value (UTF8 = 0, LIST = 3, ...)
  std::optional<int32_t> logical_type;    // LogicalType union field id (STRING = 1, LIST = 3, ...)
};

struct Statistics {
  std::optional<std::string> max;  // deprecated fields 1/2, PLAIN-encoded bytes
  std::optional<std::string> min;
  std::optional<int64_t> null_count;
  std::optional<int64_t> distinct_count;
  std::optional<std::string> max_value;  // fields 5/6
  std::optional<std::string> min_value;
};

struct ColumnChunkMeta {
  PhysicalType type = PhysicalType::kBoolean;
  std::vector<Encoding> encodings;
  std::vector<std::string> path_in_schema;
  Codec codec = Codec::kUncompressed;
  int64_t num_values = 0;
  int64_t total_uncompressed_size = 0;
  int64_t total_compressed_size = 0;
  int64_t data_page_offset = 0;
  std::optional<int64_t> dictionary_page_offset;
  std::optional<Statistics> statistics;
  int64_t file_offset = 0;  // ColumnChunk field 2: unreliable (writers put the chunk's end), unused
  std::optional<std::string> file_path;  // ColumnChunk field 1: data in another file (unsupported)
  bool encrypted = false;                // ColumnChunk fields 8/9 present (unsupported)
};

struct RowGroupMeta {
  std::vector<ColumnChunkMeta> columns;
  int64_t total_byte_size = 0;
  int64_t num_rows = 0;
  std::optional<int64_t> file_offset;
  std::optional<int64_t> total_compressed_size;
  std::optional<int16_t> ordinal;
};

struct KeyValue {
  std::string key;
  std::optional<std::string> value;
};

struct FileMetaData {
  int32_t version = 0;
  std::vector<SchemaElement> schema;  // depth-first, root first
  int64_t num_rows = 0;
  std::vector<RowGroupMeta> row_groups;
  std::vector<KeyValue> key_value_metadata;
  std::optional<std::string> created_by;
  std::vector<int32_t> column_orders;  // ColumnOrder union field id per leaf (1 = TypeDefinedOrder)
};

// A leaf column as the reader exposes it: its dotted path, type and level structure.
struct ColumnDescriptor {
  std::string name;               // top-level field name (for LIST columns, the list's name)
  std::vector<std::string> path;  // full path_in_schema
  PhysicalType type = PhysicalType::kBoolean;
  int32_t type_length = 0;  // FIXED_LEN_BYTE_ARRAY width
  int16_t max_definition_level = 0;
  int16_t max_repetition_level = 0;
  bool is_list = false;  // a 3-level (or legacy 2-level) LIST of primitives
  bool is_utf8 = false;  // converted_type UTF8 or logicalType STRING
  std::optional<int32_t> converted_type;
  int leaf_index = 0;  // position among the leaves (column chunk index)
  // LIST: definition level of the repeated node; an entry at or above it is a list element,
  // one below it an empty list, anything lower a null list.
  int16_t repeated_definition_level = 0;
  // Non-empty for leaves the reader cannot assemble (nested structs, maps, lists of lists):
  // why read_column refuses them. Such leaves are named by their dotted path.
  std::string unsupported;
};

// Page headers (PageHeader and its variants).
struct DataPageHeader {
  int32_t num_values = 0;
  Encoding encoding = Encoding::kPlain;
  Encoding definition_level_encoding = Encoding::kRle;
  Encoding repetition_level_encoding = Encoding::kRle;
};

struct DictionaryPageHeader {
  int32_t num_values = 0;
  Encoding encoding = Encoding::kPlain;
  bool is_sorted = false;
};

struct DataPageHeaderV2 {
  int32_t num_values = 0;
  int32_t num_nulls = 0;
  int32_t num_rows = 0;
  Encoding encoding = Encoding::kPlain;
  int32_t definition_levels_byte_length = 0;
  int32_t repetition_levels_byte_length = 0;
  bool is_compressed = true;
};

struct PageHeader {
  PageType type = PageType::kDataPage;
  int32_t uncompressed_page_size = 0;
  int32_t compressed_page_size = 0;
  std::optional<int32_t> crc;
  std::optional<DataPageHeader> data_page;
  std::optional<DictionaryPageHeader> dictionary_page;
  std::optional<DataPageHeaderV2> data_page_v2;
  std::optional<Statistics> statistics;  // of a data page: written, not parsed (unused)
};

}  // namespace jp::io
