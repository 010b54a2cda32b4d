#include "parquet_test_builder.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "jp/io/byte_util.h"
#include "jp/io/compression.h"
#include "jp/io/parquet_metadata.h"
#include "jp/io/rle_hybrid_encoder.h"

namespace jp::io::testing {

SchemaElement root_element(int32_t num_children) {
  SchemaElement element;
  element.name = "schema";
  element.num_children = num_children;
  return element;
}

SchemaElement leaf_element(std::string name, PhysicalType type, Repetition repetition,
                           std::optional<int32_t> converted_type,
                           std::optional<int32_t> logical_type) {
  SchemaElement element;
  element.name = std::move(name);
  element.type = type;
  element.repetition = repetition;
  element.converted_type = converted_type;
  element.logical_type = logical_type;
  return element;
}

SchemaElement group_element(std::string name, Repetition repetition, int32_t num_children,
                            std::optional<int32_t> converted_type,
                            std::optional<int32_t> logical_type) {
  SchemaElement element;
  element.name = std::move(name);
  element.repetition = repetition;
  element.num_children = num_children;
  element.converted_type = converted_type;
  element.logical_type = logical_type;
  return element;
}

std::vector<uint8_t> plain_bools(const std::vector<uint8_t>& values) {
  std::vector<uint8_t> out((values.size() + 7) / 8, 0);
  for (size_t i = 0; i < values.size(); ++i) {
    if (values[i]) out[i / 8] |= static_cast<uint8_t>(1u << (i % 8));
  }
  return out;
}

template <typename T>
std::vector<uint8_t> plain_fixed(const std::vector<T>& values) {
  std::vector<uint8_t> out(values.size() * sizeof(T));
  if (!values.empty()) std::memcpy(out.data(), values.data(), out.size());
  return out;
}

std::vector<uint8_t> plain_int32s(const std::vector<int32_t>& values) {
  return plain_fixed(values);
}
std::vector<uint8_t> plain_int64s(const std::vector<int64_t>& values) {
  return plain_fixed(values);
}
std::vector<uint8_t> plain_floats(const std::vector<float>& values) { return plain_fixed(values); }
std::vector<uint8_t> plain_doubles(const std::vector<double>& values) {
  return plain_fixed(values);
}

std::vector<uint8_t> plain_strings(const std::vector<std::string>& values) {
  std::vector<uint8_t> out;
  for (const std::string& value : values) {
    append_le(static_cast<uint32_t>(value.size()), &out);
    append_bytes(value, &out);
  }
  return out;
}

std::vector<uint8_t> rle_runs(const std::vector<uint32_t>& values, int bit_width) {
  std::vector<uint8_t> out;
  RleHybridEncoder(bit_width).encode(std::span<const uint32_t>(values), &out);
  return out;
}

std::vector<uint8_t> level_section(const std::vector<uint32_t>& levels, int bit_width) {
  const std::vector<uint8_t> runs = rle_runs(levels, bit_width);
  std::vector<uint8_t> out(4 + runs.size());
  const auto length = static_cast<uint32_t>(runs.size());
  std::memcpy(out.data(), &length, 4);
  std::copy(runs.begin(), runs.end(), out.begin() + 4);
  return out;
}

std::vector<uint8_t> dictionary_indices(const std::vector<uint32_t>& indices, int bit_width) {
  std::vector<uint8_t> out = {static_cast<uint8_t>(bit_width)};
  const std::vector<uint8_t> runs = rle_runs(indices, bit_width);
  out.insert(out.end(), runs.begin(), runs.end());
  return out;
}

std::vector<uint8_t> concat(std::initializer_list<std::vector<uint8_t>> parts) {
  std::vector<uint8_t> out;
  for (const auto& part : parts) out.insert(out.end(), part.begin(), part.end());
  return out;
}

namespace {
std::vector<uint8_t> compressed(Codec codec, const std::vector<uint8_t>& bytes) {
  std::vector<uint8_t> out;
  Status status = compress(codec, bytes, &out);
  if (!status) throw std::runtime_error(status.message());
  return out;
}
}  // namespace

TestPage data_page_v1(Codec codec, int32_t num_values, Encoding encoding,
                      const std::vector<uint8_t>& levels_and_values) {
  TestPage page;
  page.body = compressed(codec, levels_and_values);
  page.header.type = PageType::kDataPage;
  page.header.uncompressed_page_size = static_cast<int32_t>(levels_and_values.size());
  page.header.compressed_page_size = static_cast<int32_t>(page.body.size());
  page.header.data_page = DataPageHeader{num_values, encoding, Encoding::kRle, Encoding::kRle};
  return page;
}

TestPage data_page_v2(Codec codec, int32_t num_values, int32_t num_nulls, int32_t num_rows,
                      Encoding encoding, const std::vector<uint8_t>& rep_levels,
                      const std::vector<uint8_t>& def_levels, const std::vector<uint8_t>& values,
                      bool compress_values) {
  TestPage page;
  const std::vector<uint8_t> stored_values = compress_values ? compressed(codec, values) : values;
  page.body = concat({rep_levels, def_levels, stored_values});
  page.header.type = PageType::kDataPageV2;
  page.header.uncompressed_page_size =
      static_cast<int32_t>(rep_levels.size() + def_levels.size() + values.size());
  page.header.compressed_page_size = static_cast<int32_t>(page.body.size());
  DataPageHeaderV2 v2;
  v2.num_values = num_values;
  v2.num_nulls = num_nulls;
  v2.num_rows = num_rows;
  v2.encoding = encoding;
  v2.definition_levels_byte_length = static_cast<int32_t>(def_levels.size());
  v2.repetition_levels_byte_length = static_cast<int32_t>(rep_levels.size());
  v2.is_compressed = compress_values;
  page.header.data_page_v2 = v2;
  return page;
}

TestPage dictionary_page(Codec codec, int32_t num_values, const std::vector<uint8_t>& plain) {
  TestPage page;
  page.body = compressed(codec, plain);
  page.header.type = PageType::kDictionaryPage;
  page.header.uncompressed_page_size = static_cast<int32_t>(plain.size());
  page.header.compressed_page_size = static_cast<int32_t>(page.body.size());
  page.header.dictionary_page = DictionaryPageHeader{num_values, Encoding::kPlainDictionary, false};
  return page;
}

TestFileBuilder::TestFileBuilder(std::vector<SchemaElement> schema) {
  metadata_.version = 1;
  metadata_.schema = std::move(schema);
  metadata_.created_by = "jp test builder";
  data_ = {'P', 'A', 'R', '1'};
}

void TestFileBuilder::begin_row_group(int64_t num_rows) {
  metadata_.row_groups.emplace_back().num_rows = num_rows;
  metadata_.num_rows += num_rows;
}

void TestFileBuilder::add_chunk(PhysicalType type, std::vector<std::string> path, Codec codec,
                                const std::vector<TestPage>& pages) {
  ColumnChunkMeta meta;
  meta.type = type;
  meta.path_in_schema = std::move(path);
  meta.codec = codec;
  meta.encodings = {Encoding::kPlain, Encoding::kRle};
  bool first_data_page = true;
  for (const TestPage& page : pages) {
    const auto offset = static_cast<int64_t>(data_.size());
    serialize_page_header(page.header, &data_);
    const auto header_size = static_cast<int64_t>(data_.size()) - offset;
    data_.insert(data_.end(), page.body.begin(), page.body.end());
    meta.total_compressed_size += header_size + page.header.compressed_page_size;
    meta.total_uncompressed_size += header_size + page.header.uncompressed_page_size;
    if (page.header.type == PageType::kDictionaryPage) {
      if (!meta.dictionary_page_offset) meta.dictionary_page_offset = offset;
      continue;
    }
    if (first_data_page) {
      meta.data_page_offset = offset;
      first_data_page = false;
    }
    if (page.header.data_page) meta.num_values += page.header.data_page->num_values;
    if (page.header.data_page_v2) meta.num_values += page.header.data_page_v2->num_values;
  }
  if (first_data_page) meta.data_page_offset = static_cast<int64_t>(data_.size());
  meta.file_offset = static_cast<int64_t>(data_.size());
  RowGroupMeta& group = metadata_.row_groups.back();
  group.total_byte_size += meta.total_uncompressed_size;
  group.columns.push_back(std::move(meta));
}

std::vector<uint8_t> TestFileBuilder::finish() {
  std::vector<uint8_t> out = data_;
  const size_t footer_start = out.size();
  serialize_file_metadata(metadata_, &out);
  append_le(static_cast<uint32_t>(out.size() - footer_start), &out);
  append_bytes(std::string_view("PAR1"), &out);
  return out;
}

}  // namespace jp::io::testing
