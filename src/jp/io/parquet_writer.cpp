#include "jp/io/parquet_writer.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <string_view>
#include <unordered_map>
#include <utility>

#include "jp/core/file_util.h"
#include "jp/io/byte_util.h"
#include "jp/io/compression.h"
#include "jp/io/message_text.h"
#include "jp/io/parquet_metadata.h"
#include "jp/io/rle_hybrid_encoder.h"
#include "jp/io/utf8.h"

namespace jp::io {

struct ParquetWriter::PendingColumn {
  enum class Kind { kBool, kInt32, kInt64, kDouble, kString, kDoubleList };
  std::string name;
  Kind kind = Kind::kBool;
  std::vector<uint8_t> bools;
  std::vector<int32_t> int32s;
  std::vector<int64_t> int64s;
  std::vector<double> doubles;
  std::vector<std::string> strings;
  std::vector<std::vector<double>> lists;

  size_t rows() const {
    switch (kind) {
      case Kind::kBool:
        return bools.size();
      case Kind::kInt32:
        return int32s.size();
      case Kind::kInt64:
        return int64s.size();
      case Kind::kDouble:
        return doubles.size();
      case Kind::kString:
        return strings.size();
      case Kind::kDoubleList:
        return lists.size();
    }
    return 0;
  }
};

namespace {

// ---- per-type PLAIN encoding, statistics and dictionary keys ----

void plain_encode(std::span<const uint8_t> values, std::vector<uint8_t>* out) {
  // Booleans: bit-packed, LSB first.
  const size_t at = out->size();
  out->resize(at + (values.size() + 7) / 8, 0);
  for (size_t i = 0; i < values.size(); ++i) {
    if (values[i]) (*out)[at + i / 8] |= static_cast<uint8_t>(1u << (i % 8));
  }
}

template <typename T>
void plain_encode(std::span<const T> values, std::vector<uint8_t>* out) {
  const size_t at = out->size();
  out->resize(at + values.size() * sizeof(T));
  if (!values.empty()) std::memcpy(out->data() + at, values.data(), values.size() * sizeof(T));
}

void plain_encode(std::span<const std::string> values, std::vector<uint8_t>* out) {
  for (const std::string& value : values) {
    append_le(static_cast<uint32_t>(value.size()), out);
    append_bytes(value, out);
  }
}

template <typename T>
size_t plain_size(const T&) {
  return sizeof(T);
}
size_t plain_size(const std::string& value) { return 4 + value.size(); }

template <typename T>
std::string stat_bytes(const T& value) {
  std::string bytes(sizeof(T), '\0');
  std::memcpy(bytes.data(), &value, sizeof(T));
  return bytes;
}
std::string stat_bytes(const std::string& value) { return value; }

template <typename T>
bool excluded_from_stats(const T&) {
  return false;
}
bool excluded_from_stats(const double& value) { return std::isnan(value); }

// Dictionary keys: doubles by bit pattern, so -0.0 / 0.0 and distinct NaNs stay distinct.
template <typename T>
T dictionary_key(const T& value) {
  return value;
}
uint64_t dictionary_key(const double& value) { return std::bit_cast<uint64_t>(value); }
std::string_view dictionary_key(const std::string& value) { return value; }

template <typename T>
std::optional<Statistics> make_statistics(std::span<const T> values, int64_t null_count,
                                          bool deprecated_min_max) {
  Statistics stats;
  stats.null_count = null_count;
  const T* min = nullptr;
  const T* max = nullptr;
  for (const T& value : values) {
    if (excluded_from_stats(value)) continue;
    if (min == nullptr || value < *min) min = &value;
    if (max == nullptr || *max < value) max = &value;
  }
  if (min != nullptr) {
    T low = *min;
    T high = *max;
    if constexpr (std::is_same_v<T, double>) {
      // The spec asks for -0.0 as a zero minimum and +0.0 as a zero maximum.
      if (low == 0.0) low = -0.0;
      if (high == 0.0) high = 0.0;
    }
    stats.min_value = stat_bytes(low);
    stats.max_value = stat_bytes(high);
    if (deprecated_min_max) {
      stats.min = stats.min_value;
      stats.max = stats.max_value;
    }
  }
  return stats;
}

struct ChunkSpec {
  PhysicalType type = PhysicalType::kBoolean;
  std::vector<std::string> path;
  bool is_list = false;
};

Status append_page(PageHeader header, std::span<const uint8_t> body, Codec codec,
                   std::vector<uint8_t>* scratch, std::vector<uint8_t>* out,
                   ColumnChunkMeta* meta) {
  constexpr size_t kMaxPageSize = std::numeric_limits<int32_t>::max();
  Status status = compress(codec, body, scratch);
  if (!status) return status;
  if (body.size() > kMaxPageSize || scratch->size() > kMaxPageSize) {
    return Status::error("page of " + std::to_string(body.size()) + " bytes is too large");
  }
  header.uncompressed_page_size = static_cast<int32_t>(body.size());
  header.compressed_page_size = static_cast<int32_t>(scratch->size());
  const size_t header_start = out->size();
  serialize_page_header(header, out);
  const auto header_size = static_cast<int64_t>(out->size() - header_start);
  out->insert(out->end(), scratch->begin(), scratch->end());
  meta->total_uncompressed_size += header_size + static_cast<int64_t>(body.size());
  meta->total_compressed_size += header_size + static_cast<int64_t>(scratch->size());
  return Status::ok();
}

void append_levels(const std::vector<uint8_t>& levels, int max_level, std::vector<uint8_t>* out) {
  const size_t length_at = out->size();
  append_le(uint32_t{0}, out);
  RleHybridEncoder(RleHybridEncoder::bit_width_for(static_cast<uint32_t>(max_level)))
      .encode(std::span<const uint8_t>(levels), out);
  const auto length = static_cast<uint32_t>(out->size() - length_at - 4);
  std::memcpy(out->data() + length_at, &length, sizeof(length));
}

// Writes one column chunk: an optional dictionary page, then data pages v1 of about
// options.data_page_size bytes of values each, split at row boundaries. `values` are the
// chunk's non-null leaf values; for LIST columns `row_offsets` (rows + 1 entries from 0)
// says which belong to which row, for flat columns it is empty.
template <typename T>
Status write_chunk(const ChunkSpec& spec, std::span<const T> values,
                   std::span<const int64_t> row_offsets, int64_t rows, const WriterOptions& options,
                   std::vector<uint8_t>* out, ColumnChunkMeta* meta) {
  const bool use_dictionary = options.dictionary && !std::is_same_v<T, uint8_t>;
  meta->type = spec.type;
  meta->path_in_schema = spec.path;
  meta->codec = options.codec;
  meta->encodings = use_dictionary ? std::vector<Encoding>{Encoding::kPlain, Encoding::kRle,
                                                           Encoding::kRleDictionary}
                                   : std::vector<Encoding>{Encoding::kPlain, Encoding::kRle};
  const auto row_begin = [&](int64_t row) {
    return spec.is_list ? row_offsets[static_cast<size_t>(row)] : row;
  };

  std::vector<uint8_t> scratch;
  std::vector<uint8_t> body;
  const int64_t chunk_start = static_cast<int64_t>(out->size());

  std::vector<uint32_t> indices;
  int bit_width = 0;
  if (use_dictionary) {
    using Key = decltype(dictionary_key(std::declval<const T&>()));
    std::unordered_map<Key, uint32_t> positions;
    std::vector<T> entries;
    indices.reserve(values.size());
    for (const T& value : values) {
      const auto [it, inserted] =
          positions.try_emplace(dictionary_key(value), static_cast<uint32_t>(entries.size()));
      if (inserted) entries.push_back(value);
      indices.push_back(it->second);
    }
    // At least one bit, as parquet-cpp writes it, for readers that mishandle width 0.
    bit_width = std::max(1, RleHybridEncoder::bit_width_for(
                                static_cast<uint32_t>(entries.empty() ? 0 : entries.size() - 1)));
    body.clear();
    plain_encode(std::span<const T>(entries), &body);
    PageHeader header;
    header.type = PageType::kDictionaryPage;
    header.dictionary_page =
        DictionaryPageHeader{static_cast<int32_t>(entries.size()), Encoding::kPlain, false};
    meta->dictionary_page_offset = chunk_start;
    Status status = append_page(header, body, options.codec, &scratch, out, meta);
    if (!status) return status;
  }
  meta->data_page_offset = static_cast<int64_t>(out->size());

  const int max_def = spec.is_list ? 3 : 1;
  std::vector<uint8_t> def_levels;
  std::vector<uint8_t> rep_levels;
  int64_t entries_total = 0;
  int64_t row = 0;
  while (row < rows) {
    // Rows for this page: at least one, then until the values reach the target size.
    int64_t page_end = row;
    size_t page_bytes = 0;
    while (page_end < rows &&
           (page_end == row || page_bytes < static_cast<size_t>(options.data_page_size))) {
      for (int64_t v = row_begin(page_end); v < row_begin(page_end + 1); ++v) {
        page_bytes += plain_size(values[static_cast<size_t>(v)]);
      }
      ++page_end;
    }
    const int64_t value_begin = row_begin(row);
    const int64_t value_end = row_begin(page_end);

    def_levels.clear();
    rep_levels.clear();
    if (spec.is_list) {
      for (int64_t r = row; r < page_end; ++r) {
        const int64_t length = row_begin(r + 1) - row_begin(r);
        if (length == 0) {
          rep_levels.push_back(0);
          def_levels.push_back(1);  // the list is defined but empty
        }
        for (int64_t element = 0; element < length; ++element) {
          rep_levels.push_back(element == 0 ? 0 : 1);
          def_levels.push_back(3);
        }
      }
    } else {
      def_levels.assign(static_cast<size_t>(page_end - row), 1);
    }
    const auto entries = static_cast<int64_t>(def_levels.size());

    body.clear();
    if (spec.is_list) append_levels(rep_levels, 1, &body);
    append_levels(def_levels, max_def, &body);
    const auto page_values = values.subspan(static_cast<size_t>(value_begin),
                                            static_cast<size_t>(value_end - value_begin));
    if (use_dictionary) {
      body.push_back(static_cast<uint8_t>(bit_width));
      RleHybridEncoder(bit_width).encode(std::span<const uint32_t>(indices).subspan(
                                             static_cast<size_t>(value_begin), page_values.size()),
                                         &body);
    } else {
      plain_encode(page_values, &body);
    }
    if (entries > std::numeric_limits<int32_t>::max()) {
      return Status::error("too many values for one page");
    }
    PageHeader header;
    header.type = PageType::kDataPage;
    header.data_page = DataPageHeader{static_cast<int32_t>(entries),
                                      use_dictionary ? Encoding::kRleDictionary : Encoding::kPlain,
                                      Encoding::kRle, Encoding::kRle};
    Status status = append_page(header, body, options.codec, &scratch, out, meta);
    if (!status) return status;
    entries_total += entries;
    row = page_end;
  }
  meta->num_values = entries_total;
  meta->file_offset = chunk_start;
  meta->statistics = make_statistics(values, entries_total - static_cast<int64_t>(values.size()),
                                     !std::is_same_v<T, std::string>);
  return Status::ok();
}

SchemaElement leaf_element(std::string name, PhysicalType type) {
  SchemaElement element;
  element.name = std::move(name);
  element.type = type;
  element.repetition = Repetition::kOptional;
  return element;
}

}  // namespace

ParquetWriter::ParquetWriter(WriterOptions options) : options_(std::move(options)) {}

void ParquetWriter::add_bool_column(std::string name, std::vector<uint8_t> values) {
  auto column = std::make_shared<PendingColumn>();
  column->name = std::move(name);
  column->kind = PendingColumn::Kind::kBool;
  for (uint8_t& value : values) value = value != 0 ? 1 : 0;
  column->bools = std::move(values);
  columns_.push_back(std::move(column));
}

void ParquetWriter::add_int64_column(std::string name, std::vector<int64_t> values) {
  auto column = std::make_shared<PendingColumn>();
  column->name = std::move(name);
  column->kind = PendingColumn::Kind::kInt64;
  column->int64s = std::move(values);
  columns_.push_back(std::move(column));
}

void ParquetWriter::add_int32_column(std::string name, std::vector<int32_t> values) {
  auto column = std::make_shared<PendingColumn>();
  column->name = std::move(name);
  column->kind = PendingColumn::Kind::kInt32;
  column->int32s = std::move(values);
  columns_.push_back(std::move(column));
}

void ParquetWriter::add_double_column(std::string name, std::vector<double> values) {
  auto column = std::make_shared<PendingColumn>();
  column->name = std::move(name);
  column->kind = PendingColumn::Kind::kDouble;
  column->doubles = std::move(values);
  columns_.push_back(std::move(column));
}

void ParquetWriter::add_string_column(std::string name, std::vector<std::string> values) {
  auto column = std::make_shared<PendingColumn>();
  column->name = std::move(name);
  column->kind = PendingColumn::Kind::kString;
  column->strings = std::move(values);
  columns_.push_back(std::move(column));
}

void ParquetWriter::add_double_list_column(std::string name,
                                           std::vector<std::vector<double>> values) {
  auto column = std::make_shared<PendingColumn>();
  column->name = std::move(name);
  column->kind = PendingColumn::Kind::kDoubleList;
  column->lists = std::move(values);
  columns_.push_back(std::move(column));
}

Expected<std::vector<uint8_t>> ParquetWriter::to_bytes() const {
  using Kind = PendingColumn::Kind;
  const std::string context = "parquet writer";
  if (!is_supported_codec(options_.codec)) {
    return Error{context + ": unsupported codec " + std::string(to_string(options_.codec))};
  }
  if (options_.row_group_size <= 0 || options_.data_page_size <= 0) {
    return Error{context + ": row_group_size and data_page_size must be positive"};
  }
  const size_t rows = columns_.empty() ? 0 : columns_.front()->rows();
  std::set<std::string_view> names;
  for (const auto& column : columns_) {
    const std::string where = context + ": column '" + printable(column->name) + "': ";
    if (column->name.empty()) return Error{context + ": a column has an empty name"};
    if (!names.insert(column->name).second) return Error{where + "duplicate column name"};
    if (column->rows() != rows) {
      return Error{where + std::to_string(column->rows()) + " rows, column '" +
                   printable(columns_.front()->name) + "' has " + std::to_string(rows)};
    }
    if (column->kind == Kind::kString) {
      for (size_t row = 0; row < column->strings.size(); ++row) {
        if (!is_valid_utf8(column->strings[row])) {
          return Error{where + "invalid UTF-8 in row " + std::to_string(row)};
        }
      }
    }
  }

  FileMetaData metadata;
  metadata.version = 1;
  metadata.num_rows = static_cast<int64_t>(rows);
  metadata.created_by = options_.created_by;
  metadata.key_value_metadata = options_.key_value_metadata;
  SchemaElement root;
  root.name = "schema";
  root.num_children = static_cast<int32_t>(columns_.size());
  metadata.schema.push_back(root);
  std::vector<ChunkSpec> specs;
  for (const auto& column : columns_) {
    ChunkSpec spec;
    spec.path = {column->name};
    switch (column->kind) {
      case Kind::kBool:
        spec.type = PhysicalType::kBoolean;
        break;
      case Kind::kInt32:
        spec.type = PhysicalType::kInt32;
        break;
      case Kind::kInt64:
        spec.type = PhysicalType::kInt64;
        break;
      case Kind::kDouble:
        spec.type = PhysicalType::kDouble;
        break;
      case Kind::kString:
        spec.type = PhysicalType::kByteArray;
        break;
      case Kind::kDoubleList:
        spec.type = PhysicalType::kDouble;
        spec.is_list = true;
        spec.path = {column->name, "list", "element"};
        break;
    }
    if (spec.is_list) {
      // optional group <name> (LIST) { repeated group list { optional double element; } }
      SchemaElement list;
      list.name = column->name;
      list.repetition = Repetition::kOptional;
      list.num_children = 1;
      list.converted_type = kConvertedList;
      list.logical_type = kLogicalList;
      metadata.schema.push_back(list);
      SchemaElement repeated;
      repeated.name = "list";
      repeated.repetition = Repetition::kRepeated;
      repeated.num_children = 1;
      metadata.schema.push_back(repeated);
      metadata.schema.push_back(leaf_element("element", PhysicalType::kDouble));
    } else {
      SchemaElement leaf = leaf_element(column->name, spec.type);
      if (column->kind == Kind::kString) {
        leaf.converted_type = kConvertedUtf8;
        leaf.logical_type = kLogicalString;
      }
      metadata.schema.push_back(leaf);
    }
    metadata.column_orders.push_back(1);  // TypeDefinedOrder
    specs.push_back(std::move(spec));
  }

  std::vector<uint8_t> out;
  append_bytes(std::string_view("PAR1"), &out);
  const auto group_size = static_cast<size_t>(options_.row_group_size);
  std::vector<double> list_values;
  std::vector<int64_t> list_offsets;
  for (size_t begin = 0; begin < rows; begin += group_size) {
    const size_t end = std::min(rows, begin + group_size);
    const auto count = static_cast<int64_t>(end - begin);
    RowGroupMeta& group = metadata.row_groups.emplace_back();
    group.num_rows = count;
    group.file_offset = static_cast<int64_t>(out.size());
    group.ordinal = static_cast<int16_t>(
        std::min<size_t>(metadata.row_groups.size() - 1, std::numeric_limits<int16_t>::max()));
    for (size_t c = 0; c < columns_.size(); ++c) {
      const PendingColumn& column = *columns_[c];
      ColumnChunkMeta& meta = group.columns.emplace_back();
      Status status;
      switch (column.kind) {
        case Kind::kBool:
          status =
              write_chunk(specs[c], std::span<const uint8_t>(column.bools).subspan(begin, count),
                          {}, count, options_, &out, &meta);
          break;
        case Kind::kInt32:
          status =
              write_chunk(specs[c], std::span<const int32_t>(column.int32s).subspan(begin, count),
                          {}, count, options_, &out, &meta);
          break;
        case Kind::kInt64:
          status =
              write_chunk(specs[c], std::span<const int64_t>(column.int64s).subspan(begin, count),
                          {}, count, options_, &out, &meta);
          break;
        case Kind::kDouble:
          status =
              write_chunk(specs[c], std::span<const double>(column.doubles).subspan(begin, count),
                          {}, count, options_, &out, &meta);
          break;
        case Kind::kString:
          status = write_chunk(specs[c],
                               std::span<const std::string>(column.strings).subspan(begin, count),
                               {}, count, options_, &out, &meta);
          break;
        case Kind::kDoubleList: {
          list_values.clear();
          list_offsets.assign(1, 0);
          for (size_t row = begin; row < end; ++row) {
            const std::vector<double>& list = column.lists[row];
            list_values.insert(list_values.end(), list.begin(), list.end());
            list_offsets.push_back(static_cast<int64_t>(list_values.size()));
          }
          status =
              write_chunk(specs[c], std::span<const double>(list_values),
                          std::span<const int64_t>(list_offsets), count, options_, &out, &meta);
          break;
        }
      }
      if (!status)
        return Error{context + ": column '" + printable(column.name) + "': " + status.message()};
      group.total_byte_size += meta.total_uncompressed_size;
      group.total_compressed_size =
          group.total_compressed_size.value_or(0) + meta.total_compressed_size;
    }
  }

  const size_t footer_start = out.size();
  serialize_file_metadata(metadata, &out);
  append_le(static_cast<uint32_t>(out.size() - footer_start), &out);
  append_bytes(std::string_view("PAR1"), &out);
  return out;
}

Status ParquetWriter::write(const std::filesystem::path& path) const {
  Expected<std::vector<uint8_t>> bytes = to_bytes();
  if (!bytes) return Status::error(path.string() + ": " + bytes.error());
  return write_file_atomic(path, std::span<const uint8_t>(*bytes));
}

}  // namespace jp::io
