// ParquetFile on hand-built files: shapes and features our writer does not produce (nulls,
// REQUIRED columns, data pages v2, dictionary + PLAIN fallback pages, LIST layouts with null
// and empty lists, every codec, BOOLEAN RLE, INT96 / FLBA / FLOAT), and errors for
// unsupported or inconsistent input, each naming the file, the column and the cause.
#include "jp/io/parquet_reader.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "jp/io/byte_util.h"
#include "jp/io/parquet_metadata.h"
#include "parquet_test_builder.h"

namespace jp::io {
namespace {

using namespace jp::io::testing;

constexpr auto kOptional = Repetition::kOptional;
constexpr auto kRequired = Repetition::kRequired;
constexpr auto kRepeated = Repetition::kRepeated;

ParquetFile open_bytes(std::vector<uint8_t> bytes, const std::string& name = "test.parquet") {
  Expected<ParquetFile> file = ParquetFile::from_bytes(std::move(bytes), name);
  if (!file) ADD_FAILURE() << file.error();
  return std::move(file).value();
}

Column read(const ParquetFile& file, const std::string& name) {
  Expected<Column> column = file.read_column(name);
  if (!column) ADD_FAILURE() << column.error();
  return std::move(column).value();
}

std::string read_error(const std::vector<uint8_t>& bytes, const std::string& column) {
  Expected<ParquetFile> file = ParquetFile::from_bytes(bytes, "bad.parquet");
  if (!file) return file.error();
  Expected<Column> result = file->read_column(column);
  return result ? std::string("(no error)") : result.error();
}

// One OPTIONAL column with nulls: rows 0..9, null where row % 3 == 1.
std::vector<uint32_t> null_pattern_levels(int rows) {
  std::vector<uint32_t> levels;
  for (int row = 0; row < rows; ++row) levels.push_back(row % 3 == 1 ? 0 : 1);
  return levels;
}

TEST(ParquetReader, OptionalColumnsWithNulls) {
  const int rows = 10;
  const std::vector<uint32_t> def = null_pattern_levels(rows);
  std::vector<int32_t> ints;
  std::vector<double> doubles;
  std::vector<std::string> strings;
  std::vector<uint8_t> bools;
  for (int row = 0; row < rows; ++row) {
    if (def[row] == 0) continue;
    ints.push_back(row * 10);
    doubles.push_back(row + 0.5);
    strings.push_back("s" + std::to_string(row));
    bools.push_back(row % 2);
  }
  TestFileBuilder builder({root_element(4), leaf_element("i", PhysicalType::kInt32, kOptional),
                           leaf_element("d", PhysicalType::kDouble, kOptional),
                           leaf_element("s", PhysicalType::kByteArray, kOptional, kConvertedUtf8),
                           leaf_element("b", PhysicalType::kBoolean, kOptional)});
  builder.begin_row_group(rows);
  const auto levels = level_section(def, 1);
  builder.add_chunk(PhysicalType::kInt32, {"i"}, Codec::kUncompressed,
                    {data_page_v1(Codec::kUncompressed, rows, Encoding::kPlain,
                                  concat({levels, plain_int32s(ints)}))});
  builder.add_chunk(PhysicalType::kDouble, {"d"}, Codec::kSnappy,
                    {data_page_v1(Codec::kSnappy, rows, Encoding::kPlain,
                                  concat({levels, plain_doubles(doubles)}))});
  builder.add_chunk(PhysicalType::kByteArray, {"s"}, Codec::kGzip,
                    {data_page_v1(Codec::kGzip, rows, Encoding::kPlain,
                                  concat({levels, plain_strings(strings)}))});
  builder.add_chunk(
      PhysicalType::kBoolean, {"b"}, Codec::kZstd,
      {data_page_v1(Codec::kZstd, rows, Encoding::kPlain, concat({levels, plain_bools(bools)}))});
  const ParquetFile file = open_bytes(builder.finish());
  ASSERT_EQ(file.num_rows(), rows);
  const Column i = read(file, "i");
  const Column d = read(file, "d");
  const Column s = read(file, "s");
  const Column b = read(file, "b");
  EXPECT_EQ(i.null_count(), 3);
  EXPECT_EQ(s.null_count(), 3);
  for (int row = 0; row < rows; ++row) {
    const bool present = row % 3 != 1;
    EXPECT_EQ(i.valid(row), present);
    EXPECT_EQ(d.valid(row), present);
    EXPECT_EQ(s.valid(row), present);
    EXPECT_EQ(b.valid(row), present);
    EXPECT_EQ(i.int32s()[row], present ? row * 10 : 0);
    EXPECT_EQ(d.doubles()[row], present ? row + 0.5 : 0.0);
    EXPECT_EQ(s.bytes(row), present ? "s" + std::to_string(row) : "");
    EXPECT_EQ(b.bools()[row], present ? row % 2 : 0);
  }
}

TEST(ParquetReader, RequiredColumnsHaveNoLevels) {
  TestFileBuilder builder({root_element(2), leaf_element("x", PhysicalType::kInt64, kRequired),
                           leaf_element("f", PhysicalType::kFloat, kRequired)});
  builder.begin_row_group(3);
  builder.add_chunk(PhysicalType::kInt64, {"x"}, Codec::kUncompressed,
                    {data_page_v1(Codec::kUncompressed, 3, Encoding::kPlain,
                                  plain_int64s({-1, int64_t{1} << 50, 3}))});
  builder.add_chunk(PhysicalType::kFloat, {"f"}, Codec::kUncompressed,
                    {data_page_v1(Codec::kUncompressed, 3, Encoding::kPlain,
                                  plain_floats({1.5f, -0.25f, 3e38f}))});
  const ParquetFile file = open_bytes(builder.finish());
  const Column x = read(file, "x");
  EXPECT_EQ(x.descriptor().max_definition_level, 0);
  EXPECT_EQ(std::vector<int64_t>(x.int64s().begin(), x.int64s().end()),
            (std::vector<int64_t>{-1, int64_t{1} << 50, 3}));
  EXPECT_EQ(x.null_count(), 0);
  const Column f = read(file, "f");
  EXPECT_EQ(std::vector<float>(f.floats().begin(), f.floats().end()),
            (std::vector<float>{1.5f, -0.25f, 3e38f}));
}

TEST(ParquetReader, DictionaryThenPlainFallbackOverSeveralPagesAndRowGroups) {
  // Row group 0: dictionary page, a dictionary-encoded page, then a PLAIN page (pyarrow's
  // fallback). Row group 1: its own dictionary.
  TestFileBuilder builder({root_element(1), leaf_element("s", PhysicalType::kByteArray, kOptional,
                                                         kConvertedUtf8, kLogicalString)});
  const std::vector<std::string> dict0 = {"alpha", "beta", "gamma"};
  builder.begin_row_group(7);
  builder.add_chunk(
      PhysicalType::kByteArray, {"s"}, Codec::kSnappy,
      {dictionary_page(Codec::kSnappy, 3, plain_strings(dict0)),
       data_page_v1(Codec::kSnappy, 4, Encoding::kPlainDictionary,
                    concat({level_section({1, 1, 1, 1}, 1), dictionary_indices({2, 0, 1, 2}, 2)})),
       data_page_v1(Codec::kSnappy, 3, Encoding::kPlain,
                    concat({level_section({1, 0, 1}, 1), plain_strings({"delta", "eps"})}))});
  builder.begin_row_group(2);
  builder.add_chunk(
      PhysicalType::kByteArray, {"s"}, Codec::kSnappy,
      {dictionary_page(Codec::kSnappy, 1, plain_strings({"zeta"})),
       data_page_v1(Codec::kSnappy, 2, Encoding::kRleDictionary,
                    concat({level_section({1, 1}, 1), dictionary_indices({0, 0}, 1)}))});
  const ParquetFile file = open_bytes(builder.finish());
  const Column s = read(file, "s");
  ASSERT_EQ(s.num_slots(), 9);
  const std::vector<std::string> expected = {"gamma", "alpha", "beta", "gamma", "delta",
                                             "",      "eps",   "zeta", "zeta"};
  for (int row = 0; row < 9; ++row) {
    EXPECT_EQ(s.bytes(row), expected[row]) << row;
    EXPECT_EQ(s.valid(row), row != 5) << row;
  }
  Expected<std::vector<ParquetFile::PageInfo>> pages = file.page_infos(0, 0);
  ASSERT_TRUE(pages) << pages.error();
  ASSERT_EQ(pages->size(), 3u);
  EXPECT_EQ((*pages)[0].type, PageType::kDictionaryPage);
  EXPECT_EQ((*pages)[1].encoding, Encoding::kPlainDictionary);
  EXPECT_EQ((*pages)[2].encoding, Encoding::kPlain);
  EXPECT_EQ((*pages)[2].num_values, 3);
}

TEST(ParquetReader, DictionaryIndicesOfEveryWidthAndTypes) {
  // A dictionary of 600 doubles needs 10 bits; indices run past num_values in the last group.
  std::vector<double> dict;
  for (int i = 0; i < 600; ++i) dict.push_back(i * 1.25 - 7);
  std::vector<uint32_t> indices;
  for (int i = 0; i < 1001; ++i) indices.push_back(static_cast<uint32_t>((i * 37) % 600));
  TestFileBuilder builder({root_element(1), leaf_element("d", PhysicalType::kDouble, kOptional)});
  builder.begin_row_group(1001);
  builder.add_chunk(PhysicalType::kDouble, {"d"}, Codec::kZstd,
                    {dictionary_page(Codec::kZstd, 600, plain_doubles(dict)),
                     data_page_v1(Codec::kZstd, 1001, Encoding::kPlainDictionary,
                                  concat({level_section(std::vector<uint32_t>(1001, 1), 1),
                                          dictionary_indices(indices, 10)}))});
  const ParquetFile file = open_bytes(builder.finish());
  const Column d = read(file, "d");
  ASSERT_EQ(d.num_slots(), 1001);
  for (int i = 0; i < 1001; ++i) EXPECT_EQ(d.doubles()[i], dict[indices[i]]);
}

TEST(ParquetReader, DataPageV2WithNullsCompressedAndNot) {
  TestFileBuilder builder({root_element(1), leaf_element("x", PhysicalType::kInt32, kOptional)});
  builder.begin_row_group(8);
  // Page 1: 5 rows, 2 nulls, values compressed; page 2: 3 rows, values stored uncompressed.
  builder.add_chunk(PhysicalType::kInt32, {"x"}, Codec::kSnappy,
                    {data_page_v2(Codec::kSnappy, 5, 2, 5, Encoding::kPlain, {},
                                  rle_runs({1, 0, 1, 0, 1}, 1), plain_int32s({10, 30, 50})),
                     data_page_v2(Codec::kSnappy, 3, 0, 3, Encoding::kPlain, {},
                                  rle_runs({1, 1, 1}, 1), plain_int32s({60, 70, 80}), false)});
  const ParquetFile file = open_bytes(builder.finish());
  const Column x = read(file, "x");
  ASSERT_EQ(x.num_slots(), 8);
  const std::vector<int32_t> expected = {10, 0, 30, 0, 50, 60, 70, 80};
  for (int row = 0; row < 8; ++row) {
    EXPECT_EQ(x.int32s()[row], expected[row]);
    EXPECT_EQ(x.valid(row), row != 1 && row != 3);
  }
}

TEST(ParquetReader, DataPageV2RowCountMustMatchItsLevels) {
  TestFileBuilder builder({root_element(1), leaf_element("x", PhysicalType::kInt32, kOptional)});
  builder.begin_row_group(2);
  builder.add_chunk(PhysicalType::kInt32, {"x"}, Codec::kUncompressed,
                    {data_page_v2(Codec::kUncompressed, 2, 0, 3, Encoding::kPlain, {},
                                  rle_runs({1, 1}, 1), plain_int32s({1, 2}))});
  const std::string error = read_error(builder.finish(), "x");
  EXPECT_NE(error.find("DATA_PAGE_V2 header says 3 rows"), std::string::npos) << error;
}

// optional group l (LIST) { repeated group list { optional double element; } }
std::vector<SchemaElement> list_schema() {
  return {root_element(1), group_element("l", kOptional, 1, kConvertedList, kLogicalList),
          group_element("list", kRepeated, 1),
          leaf_element("element", PhysicalType::kDouble, kOptional)};
}

TEST(ParquetReader, ThreeLevelListWithNullAndEmptyListsAndNullElements) {
  // Rows: [1, 2], null, [], [null, 4], [5]  (page 1: rows 0-2, page 2 (v2): rows 3-4)
  TestFileBuilder builder(list_schema());
  builder.begin_row_group(5);
  builder.add_chunk(PhysicalType::kDouble, {"l", "list", "element"}, Codec::kSnappy,
                    {data_page_v1(Codec::kSnappy, 4, Encoding::kPlain,
                                  concat({level_section({0, 1, 0, 0}, 1),
                                          level_section({3, 3, 0, 1}, 2), plain_doubles({1, 2})})),
                     data_page_v2(Codec::kSnappy, 3, 1, 2, Encoding::kPlain, rle_runs({0, 1, 0}, 1),
                                  rle_runs({2, 3, 3}, 2), plain_doubles({4, 5}))});
  const ParquetFile file = open_bytes(builder.finish());
  ASSERT_EQ(file.columns().size(), 1u);
  EXPECT_EQ(file.columns()[0].name, "l");
  EXPECT_TRUE(file.columns()[0].is_list);
  const Column l = read(file, "l");
  ASSERT_EQ(l.num_rows(), 5);
  EXPECT_EQ(std::vector<int64_t>(l.list_offsets().begin(), l.list_offsets().end()),
            (std::vector<int64_t>{0, 2, 2, 2, 4, 5}));
  EXPECT_TRUE(l.list_valid(0));
  EXPECT_FALSE(l.list_valid(1));
  EXPECT_TRUE(l.list_valid(2));
  EXPECT_TRUE(l.list_valid(3));
  ASSERT_EQ(l.num_slots(), 5);
  EXPECT_EQ(l.doubles()[0], 1);
  EXPECT_EQ(l.doubles()[1], 2);
  EXPECT_FALSE(l.valid(2));
  EXPECT_EQ(l.doubles()[3], 4);
  EXPECT_EQ(l.doubles()[4], 5);
}

TEST(ParquetReader, LegacyTwoLevelListAndBareRepeatedField) {
  // optional group a (LIST) { repeated int32 element; }  and  repeated int64 b;
  TestFileBuilder builder({root_element(2), group_element("a", kOptional, 1, kConvertedList),
                           leaf_element("element", PhysicalType::kInt32, kRepeated),
                           leaf_element("b", PhysicalType::kInt64, kRepeated)});
  builder.begin_row_group(3);
  // a: [7, 8], null, []
  builder.add_chunk(PhysicalType::kInt32, {"a", "element"}, Codec::kUncompressed,
                    {data_page_v1(Codec::kUncompressed, 4, Encoding::kPlain,
                                  concat({level_section({0, 1, 0, 0}, 1),
                                          level_section({2, 2, 0, 1}, 2), plain_int32s({7, 8})}))});
  // b: [], [1], [2, 3]
  builder.add_chunk(
      PhysicalType::kInt64, {"b"}, Codec::kUncompressed,
      {data_page_v1(Codec::kUncompressed, 4, Encoding::kPlain,
                    concat({level_section({0, 0, 0, 1}, 1), level_section({0, 1, 1, 1}, 1),
                            plain_int64s({1, 2, 3})}))});
  const ParquetFile file = open_bytes(builder.finish());
  const Column a = read(file, "a");
  EXPECT_EQ(std::vector<int64_t>(a.list_offsets().begin(), a.list_offsets().end()),
            (std::vector<int64_t>{0, 2, 2, 2}));
  EXPECT_FALSE(a.list_valid(1));
  EXPECT_TRUE(a.list_valid(2));
  EXPECT_EQ(a.int32s()[1], 8);
  const Column b = read(file, "b");
  EXPECT_EQ(std::vector<int64_t>(b.list_offsets().begin(), b.list_offsets().end()),
            (std::vector<int64_t>{0, 0, 1, 3}));
  EXPECT_EQ(b.int64s()[2], 3);
}

TEST(ParquetReader, BooleanRleEncoding) {
  // RLE booleans: a u32 length, then runs of bit width 1 (the same layout as a v1 level section).
  const std::vector<uint8_t> values = level_section({1, 1, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1}, 1);
  TestFileBuilder builder({root_element(1), leaf_element("b", PhysicalType::kBoolean, kRequired)});
  builder.begin_row_group(13);
  builder.add_chunk(PhysicalType::kBoolean, {"b"}, Codec::kUncompressed,
                    {data_page_v1(Codec::kUncompressed, 13, Encoding::kRle, values)});
  const Column b = read(open_bytes(builder.finish()), "b");
  EXPECT_EQ(std::vector<uint8_t>(b.bools().begin(), b.bools().end()),
            (std::vector<uint8_t>{1, 1, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1}));
}

TEST(ParquetReader, Int96AndFixedLenByteArrayAsBytes) {
  SchemaElement fixed = leaf_element("f", PhysicalType::kFixedLenByteArray, kOptional);
  fixed.type_length = 3;
  TestFileBuilder builder(
      {root_element(2), leaf_element("t", PhysicalType::kInt96, kOptional), fixed});
  builder.begin_row_group(2);
  std::vector<uint8_t> int96(24);
  for (int i = 0; i < 24; ++i) int96[i] = static_cast<uint8_t>(i);
  builder.add_chunk(PhysicalType::kInt96, {"t"}, Codec::kUncompressed,
                    {data_page_v1(Codec::kUncompressed, 2, Encoding::kPlain,
                                  concat({level_section({1, 1}, 1), int96}))});
  builder.add_chunk(PhysicalType::kFixedLenByteArray, {"f"}, Codec::kUncompressed,
                    {data_page_v1(Codec::kUncompressed, 2, Encoding::kPlain,
                                  concat({level_section({0, 1}, 1), {'a', 'b', 'c'}}))});
  const ParquetFile file = open_bytes(builder.finish());
  const Column t = read(file, "t");
  ASSERT_EQ(t.bytes(1).size(), 12u);
  EXPECT_EQ(static_cast<uint8_t>(t.bytes(1)[0]), 12);
  const Column f = read(file, "f");
  EXPECT_FALSE(f.valid(0));
  EXPECT_EQ(f.bytes(0), "");
  EXPECT_EQ(f.bytes(1), "abc");
}

TEST(ParquetReader, TrailingBytesAfterValuesAreAccepted) {
  // fastparquet writes eight zero bytes after the values of every page.
  TestFileBuilder builder({root_element(1), leaf_element("d", PhysicalType::kDouble, kOptional)});
  builder.begin_row_group(2);
  builder.add_chunk(PhysicalType::kDouble, {"d"}, Codec::kSnappy,
                    {data_page_v1(Codec::kSnappy, 2, Encoding::kPlain,
                                  concat({level_section({1, 1}, 1), plain_doubles({1, 2}),
                                          std::vector<uint8_t>(8, 0)}))});
  const Column d = read(open_bytes(builder.finish()), "d");
  EXPECT_EQ(d.doubles()[1], 2);
}

TEST(ParquetReader, AllEmptyStrings) {
  // No string bytes at all: the value storage stays empty (the fuzzer found a memcpy from a
  // null pointer here).
  TestFileBuilder builder(
      {root_element(1), leaf_element("s", PhysicalType::kByteArray, kOptional, kConvertedUtf8)});
  builder.begin_row_group(3);
  builder.add_chunk(PhysicalType::kByteArray, {"s"}, Codec::kUncompressed,
                    {data_page_v1(Codec::kUncompressed, 3, Encoding::kPlain,
                                  concat({level_section({1, 0, 1}, 1), plain_strings({"", ""})}))});
  const Column s = read(open_bytes(builder.finish()), "s");
  ASSERT_EQ(s.num_slots(), 3);
  EXPECT_EQ(s.bytes(0), "");
  EXPECT_FALSE(s.valid(1));
  EXPECT_TRUE(s.valid(2));
  EXPECT_EQ(s.bytes(2), "");
}

// ---- errors ----

std::vector<uint8_t> simple_file(Codec codec, Encoding encoding,
                                 std::vector<uint8_t> values = plain_int32s({1, 2})) {
  TestFileBuilder builder({root_element(1), leaf_element("x", PhysicalType::kInt32, kOptional)});
  builder.begin_row_group(2);
  builder.add_chunk(PhysicalType::kInt32, {"x"},
                    codec == Codec::kLz4 ? Codec::kUncompressed : codec,
                    {data_page_v1(codec == Codec::kLz4 ? Codec::kUncompressed : codec, 2, encoding,
                                  concat({level_section({1, 1}, 1), values}))});
  if (codec == Codec::kLz4) builder.metadata().row_groups[0].columns[0].codec = Codec::kLz4;
  return builder.finish();
}

TEST(ParquetReaderErrors, UnsupportedEncodingIsNamed) {
  const std::string error =
      read_error(simple_file(Codec::kUncompressed, Encoding::kDeltaBinaryPacked), "x");
  EXPECT_EQ(error.rfind("bad.parquet: column 'x': ", 0), 0u) << error;
  EXPECT_NE(error.find("unsupported encoding DELTA_BINARY_PACKED"), std::string::npos) << error;
}

TEST(ParquetReaderErrors, UnsupportedCodecIsNamed) {
  const std::string error = read_error(simple_file(Codec::kLz4, Encoding::kPlain), "x");
  EXPECT_NE(error.find("bad.parquet: column 'x': unsupported codec LZ4"), std::string::npos)
      << error;
}

TEST(ParquetReaderErrors, NestedStructIsRefusedClearly) {
  TestFileBuilder builder({root_element(1), group_element("s", kOptional, 2),
                           leaf_element("a", PhysicalType::kInt32, kOptional),
                           leaf_element("b", PhysicalType::kInt32, kOptional)});
  builder.begin_row_group(0);
  builder.add_chunk(PhysicalType::kInt32, {"s", "a"}, Codec::kUncompressed, {});
  builder.add_chunk(PhysicalType::kInt32, {"s", "b"}, Codec::kUncompressed, {});
  const std::vector<uint8_t> bytes = builder.finish();
  const std::string error = read_error(bytes, "s");
  EXPECT_NE(error.find("column 's.a': nested struct columns are not supported"), std::string::npos)
      << error;
  const ParquetFile file = open_bytes(bytes);
  EXPECT_EQ(file.columns()[1].name, "s.b");
}

TEST(ParquetReaderErrors, WrongMagicTooSmallAndFooterTooLong) {
  std::vector<uint8_t> bytes = simple_file(Codec::kUncompressed, Encoding::kPlain);
  std::vector<uint8_t> bad = bytes;
  bad[0] = 'X';
  EXPECT_NE(read_error(bad, "x").find("bad.parquet: not a Parquet file (missing PAR1 magic)"),
            std::string::npos);
  EXPECT_NE(read_error({'P', 'A', 'R', '1'}, "x").find("too small"), std::string::npos);
  bad = bytes;
  const uint32_t huge = 0x7fffffff;
  std::memcpy(bad.data() + bad.size() - 8, &huge, 4);
  EXPECT_NE(read_error(bad, "x").find("footer length 2147483647 larger than the file"),
            std::string::npos)
      << read_error(bad, "x");
  bad = bytes;
  std::memcpy(bad.data() + bad.size() - 4, "PARE", 4);
  EXPECT_NE(read_error(bad, "x").find("encrypted"), std::string::npos);
}

TEST(ParquetReaderErrors, AbsurdPageValueCountIsRejectedBeforeAllocating) {
  TestFileBuilder builder({root_element(1), leaf_element("x", PhysicalType::kInt32, kOptional)});
  const int32_t absurd = 2000000000;
  builder.begin_row_group(absurd);
  // A 5-byte RLE run claims two billion defined values.
  TestPage page = data_page_v1(Codec::kUncompressed, absurd, Encoding::kPlain,
                               concat({level_section({1}, 1), plain_int32s({1})}));
  builder.add_chunk(PhysicalType::kInt32, {"x"}, Codec::kUncompressed, {page});
  const std::string error = read_error(builder.finish(), "x");
  EXPECT_NE(error.find("exceeds what a file of this size can plausibly hold"), std::string::npos)
      << error;
}

TEST(ParquetReaderErrors, AbsurdListSizeInTheFooter) {
  std::vector<uint8_t> bytes = {'P', 'A', 'R', '1'};
  // FileMetaData { 1: version 1, 2: list<struct> of 2^31 elements } - then nothing.
  const std::vector<uint8_t> footer = {0x15, 0x02, 0x19, 0xfc, 0xff, 0xff, 0xff, 0xff, 0x07};
  bytes.insert(bytes.end(), footer.begin(), footer.end());
  append_le(static_cast<uint32_t>(footer.size()), &bytes);
  append_bytes(std::string_view("PAR1"), &bytes);
  const std::string error = read_error(bytes, "x");
  EXPECT_NE(error.find("invalid file metadata: FileMetaData field 2: list of 2147483647"),
            std::string::npos)
      << error;
}

TEST(ParquetReaderErrors, DictionaryIndexOutOfRange) {
  TestFileBuilder builder({root_element(1), leaf_element("x", PhysicalType::kInt32, kOptional)});
  builder.begin_row_group(2);
  builder.add_chunk(
      PhysicalType::kInt32, {"x"}, Codec::kUncompressed,
      {dictionary_page(Codec::kUncompressed, 2, plain_int32s({5, 6})),
       data_page_v1(Codec::kUncompressed, 2, Encoding::kPlainDictionary,
                    concat({level_section({1, 1}, 1), dictionary_indices({0, 3}, 2)}))});
  const std::string error = read_error(builder.finish(), "x");
  EXPECT_NE(error.find("dictionary index 3 out of range (the dictionary has 2 entries)"),
            std::string::npos)
      << error;
}

TEST(ParquetReaderErrors, InvalidUtf8NamesTheColumn) {
  for (const bool dictionary : {false, true}) {
    TestFileBuilder builder({root_element(1), leaf_element("name", PhysicalType::kByteArray,
                                                           kOptional, kConvertedUtf8)});
    builder.begin_row_group(2);
    const std::vector<std::string> values = {"ok", std::string("bad\xc3", 4)};
    if (dictionary) {
      builder.add_chunk(
          PhysicalType::kByteArray, {"name"}, Codec::kUncompressed,
          {dictionary_page(Codec::kUncompressed, 2, plain_strings(values)),
           data_page_v1(Codec::kUncompressed, 2, Encoding::kRleDictionary,
                        concat({level_section({1, 1}, 1), dictionary_indices({0, 1}, 1)}))});
    } else {
      builder.add_chunk(PhysicalType::kByteArray, {"name"}, Codec::kUncompressed,
                        {data_page_v1(Codec::kUncompressed, 2, Encoding::kPlain,
                                      concat({level_section({1, 1}, 1), plain_strings(values)}))});
    }
    const std::string error = read_error(builder.finish(), "name");
    EXPECT_NE(error.find("bad.parquet: column 'name': "), std::string::npos) << error;
    EXPECT_NE(error.find("invalid UTF-8"), std::string::npos) << error;
  }
}

TEST(ParquetReaderErrors, Utf8ValuesSplitAcrossABoundaryAreInvalid) {
  // "\xc3" + "\xa9" concatenate to valid UTF-8 (é), but each value alone is invalid.
  TestFileBuilder builder(
      {root_element(1), leaf_element("s", PhysicalType::kByteArray, kRequired, kConvertedUtf8)});
  builder.begin_row_group(2);
  builder.add_chunk(
      PhysicalType::kByteArray, {"s"}, Codec::kUncompressed,
      {data_page_v1(Codec::kUncompressed, 2, Encoding::kPlain, plain_strings({"\xc3", "\xa9"}))});
  EXPECT_NE(read_error(builder.finish(), "s").find("invalid UTF-8"), std::string::npos);
}

TEST(ParquetReaderErrors, ChunkOutsideTheFile) {
  TestFileBuilder builder({root_element(1), leaf_element("x", PhysicalType::kInt32, kOptional)});
  builder.begin_row_group(2);
  builder.add_chunk(PhysicalType::kInt32, {"x"}, Codec::kUncompressed,
                    {data_page_v1(Codec::kUncompressed, 2, Encoding::kPlain,
                                  concat({level_section({1, 1}, 1), plain_int32s({1, 2})}))});
  builder.metadata().row_groups[0].columns[0].total_compressed_size = 1 << 30;
  const std::string error = read_error(builder.finish(), "x");
  EXPECT_NE(error.find("lies outside the data region"), std::string::npos) << error;
}

TEST(ParquetReaderErrors, PageLargerThanItsChunk) {
  TestFileBuilder builder({root_element(1), leaf_element("x", PhysicalType::kInt32, kOptional)});
  builder.begin_row_group(2);
  TestPage page = data_page_v1(Codec::kUncompressed, 2, Encoding::kPlain,
                               concat({level_section({1, 1}, 1), plain_int32s({1, 2})}));
  page.header.compressed_page_size += 1000;
  builder.add_chunk(PhysicalType::kInt32, {"x"}, Codec::kUncompressed, {page});
  builder.metadata().row_groups[0].columns[0].total_compressed_size -= 1000;
  const std::string error = read_error(builder.finish(), "x");
  EXPECT_NE(error.find("runs past the end of the column chunk"), std::string::npos) << error;
}

TEST(ParquetReaderErrors, RowCountsMustAgree) {
  TestFileBuilder builder({root_element(1), leaf_element("x", PhysicalType::kInt32, kOptional)});
  builder.begin_row_group(3);  // but the chunk holds 2
  builder.add_chunk(PhysicalType::kInt32, {"x"}, Codec::kUncompressed,
                    {data_page_v1(Codec::kUncompressed, 2, Encoding::kPlain,
                                  concat({level_section({1, 1}, 1), plain_int32s({1, 2})}))});
  const std::string error = read_error(builder.finish(), "x");
  EXPECT_NE(error.find("column chunk holds 2 rows, its row group 3"), std::string::npos) << error;
}

TEST(ParquetReaderErrors, DefinitionLevelAboveMaximum) {
  // optional group a (LIST) { repeated int32 element; }: maximum definition level 2, two bits.
  TestFileBuilder builder({root_element(1), group_element("a", kOptional, 1, kConvertedList),
                           leaf_element("element", PhysicalType::kInt32, kRepeated)});
  builder.begin_row_group(1);
  builder.add_chunk(
      PhysicalType::kInt32, {"a", "element"}, Codec::kUncompressed,
      {data_page_v1(Codec::kUncompressed, 1, Encoding::kPlain,
                    concat({level_section({0}, 1), level_section({3}, 2), plain_int32s({1})}))});
  const std::string error = read_error(builder.finish(), "a");
  EXPECT_NE(error.find("definition level 3 exceeds the maximum 2"), std::string::npos) << error;
}

TEST(ParquetReaderErrors, TooFewValueBytes) {
  const std::string error =
      read_error(simple_file(Codec::kUncompressed, Encoding::kPlain, plain_int32s({1})), "x");
  EXPECT_NE(error.find("too short for 2 INT32 values"), std::string::npos) << error;
}

TEST(ParquetReaderErrors, BitPackedLevelsAreRefused) {
  TestFileBuilder builder({root_element(1), leaf_element("x", PhysicalType::kInt32, kOptional)});
  builder.begin_row_group(2);
  TestPage page = data_page_v1(Codec::kUncompressed, 2, Encoding::kPlain,
                               concat({level_section({1, 1}, 1), plain_int32s({1, 2})}));
  page.header.data_page->definition_level_encoding = Encoding::kBitPacked;
  builder.add_chunk(PhysicalType::kInt32, {"x"}, Codec::kUncompressed, {page});
  const std::string error = read_error(builder.finish(), "x");
  EXPECT_NE(error.find("definition levels encoded BIT_PACKED are not supported"), std::string::npos)
      << error;
}

TEST(ParquetReaderErrors, UnknownColumn) {
  const ParquetFile file = open_bytes(simple_file(Codec::kUncompressed, Encoding::kPlain));
  Expected<Column> column = file.read_column("nope");
  ASSERT_FALSE(column);
  EXPECT_EQ(column.error(), "test.parquet: no column 'nope'");
  EXPECT_EQ(file.find_column("nope"), -1);
  EXPECT_EQ(file.find_column("x"), 0);
}

TEST(ParquetReaderErrors, MissingRequiredMetadataField) {
  std::vector<uint8_t> bytes = {'P', 'A', 'R', '1'};
  const std::vector<uint8_t> footer = {0x15, 0x02, 0x00};  // only version
  bytes.insert(bytes.end(), footer.begin(), footer.end());
  append_le(static_cast<uint32_t>(footer.size()), &bytes);
  append_bytes(std::string_view("PAR1"), &bytes);
  const std::string error = read_error(bytes, "x");
  EXPECT_NE(error.find("FileMetaData: missing required field 'schema'"), std::string::npos)
      << error;
}

TEST(ParquetReaderErrors, AccessorOfTheWrongTypeThrows) {
  const ParquetFile file = open_bytes(simple_file(Codec::kUncompressed, Encoding::kPlain));
  const Column x = read(file, "x");
  EXPECT_THROW((void)x.doubles(), ContractError);
  EXPECT_THROW((void)x.list_offsets(), ContractError);
  EXPECT_EQ(x.int32s().size(), 2u);
}

}  // namespace
}  // namespace jp::io
