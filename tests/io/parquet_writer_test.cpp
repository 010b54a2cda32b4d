// ParquetWriter -> ParquetFile round trips: every column type, dictionary on/off, codecs,
// several row groups and pages, empty and long lists; the schema, statistics and metadata the
// writer promises; and its input errors.
#include "jp/io/parquet_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <tuple>

#include "jp/io/parquet_reader.h"
#include "support/shared_dir.h"

namespace jp::io {
namespace {

struct Table {
  std::vector<uint8_t> bools;
  std::vector<int32_t> int32s;
  std::vector<int64_t> int64s;
  std::vector<double> doubles;
  std::vector<std::string> strings;
  std::vector<std::vector<double>> lists;
};

Table make_table(size_t rows, uint32_t seed) {
  std::mt19937_64 rng(seed);
  Table table;
  const std::vector<std::string> words = {"vehicle",  "pedestrian", "",       "cyclist",
                                          "bus,stop", "quote\"d",   "Zürich", "line\nbreak"};
  for (size_t row = 0; row < rows; ++row) {
    table.bools.push_back(static_cast<uint8_t>(rng() % 2));
    table.int32s.push_back(static_cast<int32_t>(rng()) / 3);
    table.int64s.push_back(row % 5 == 0
                               ? std::numeric_limits<int64_t>::min() + static_cast<int64_t>(row)
                               : static_cast<int64_t>(rng() % 1000));
    table.doubles.push_back(row % 7 == 0 ? -0.0
                                         : std::ldexp(static_cast<double>(rng()), -40) - 1e6);
    table.strings.push_back(words[rng() % words.size()] +
                            (row % 3 == 0 ? std::to_string(row) : ""));
    std::vector<double> list;
    const size_t length = row % 4 == 0 ? 0 : rng() % 12;
    for (size_t i = 0; i < length; ++i) list.push_back(static_cast<double>(rng() % 100) / 8);
    table.lists.push_back(std::move(list));
  }
  return table;
}

ParquetWriter make_writer(const Table& table, WriterOptions options) {
  ParquetWriter writer(std::move(options));
  writer.add_bool_column("flag", table.bools);
  writer.add_int32_column("small", table.int32s);
  writer.add_int64_column("big", table.int64s);
  writer.add_double_column("x", table.doubles);
  writer.add_string_column("name", table.strings);
  writer.add_double_list_column("points", table.lists);
  return writer;
}

void expect_table(const ParquetFile& file, const Table& table) {
  const size_t rows = table.bools.size();
  ASSERT_EQ(file.num_rows(), static_cast<int64_t>(rows));
  Expected<Column> flag = file.read_column("flag");
  Expected<Column> small = file.read_column("small");
  Expected<Column> big = file.read_column("big");
  Expected<Column> x = file.read_column("x");
  Expected<Column> name = file.read_column("name");
  Expected<Column> points = file.read_column("points");
  for (const auto* column : {&flag, &small, &big, &x, &name, &points}) {
    ASSERT_TRUE(*column) << column->error();
    EXPECT_EQ((*column)->null_count(), 0);
  }
  EXPECT_EQ(std::vector<uint8_t>(flag->bools().begin(), flag->bools().end()), table.bools);
  EXPECT_EQ(std::vector<int32_t>(small->int32s().begin(), small->int32s().end()), table.int32s);
  EXPECT_EQ(std::vector<int64_t>(big->int64s().begin(), big->int64s().end()), table.int64s);
  ASSERT_EQ(x->doubles().size(), rows);
  for (size_t row = 0; row < rows; ++row) {
    // Bit-exact, including the sign of zero.
    EXPECT_EQ(std::memcmp(&x->doubles()[row], &table.doubles[row], sizeof(double)), 0) << row;
    EXPECT_EQ(name->bytes(static_cast<int64_t>(row)), table.strings[row]) << row;
  }
  ASSERT_EQ(points->num_rows(), static_cast<int64_t>(rows));
  const auto offsets = points->list_offsets();
  for (size_t row = 0; row < rows; ++row) {
    EXPECT_TRUE(points->list_valid(static_cast<int64_t>(row)));
    const std::vector<double> got(points->doubles().begin() + offsets[row],
                                  points->doubles().begin() + offsets[row + 1]);
    EXPECT_EQ(got, table.lists[row]) << row;
  }
}

class WriterRoundTrip : public ::testing::TestWithParam<std::tuple<bool, Codec>> {};

TEST_P(WriterRoundTrip, EveryTypeOverSeveralRowGroupsAndPages) {
  const auto [dictionary, codec] = GetParam();
  const Table table = make_table(2500, 7);
  WriterOptions options;
  options.dictionary = dictionary;
  options.codec = codec;
  options.row_group_size = 1000;  // 3 row groups, the last one short
  options.data_page_size = 4096;  // several pages per chunk
  Expected<std::vector<uint8_t>> bytes = make_writer(table, options).to_bytes();
  ASSERT_TRUE(bytes) << bytes.error();
  Expected<ParquetFile> file = ParquetFile::from_bytes(std::move(bytes).value(), "rt.parquet");
  ASSERT_TRUE(file) << file.error();
  EXPECT_EQ(file->metadata().row_groups.size(), 3u);
  Expected<std::vector<ParquetFile::PageInfo>> pages = file->page_infos(0, 3);
  ASSERT_TRUE(pages) << pages.error();
  EXPECT_GT(pages->size(), 1u);
  EXPECT_EQ(pages->front().type, dictionary ? PageType::kDictionaryPage : PageType::kDataPage);
  EXPECT_EQ(pages->back().encoding, dictionary ? Encoding::kRleDictionary : Encoding::kPlain);
  expect_table(*file, table);
}

INSTANTIATE_TEST_SUITE_P(Options, WriterRoundTrip,
                         ::testing::Combine(::testing::Bool(),
                                            ::testing::Values(Codec::kUncompressed, Codec::kSnappy,
                                                              Codec::kGzip, Codec::kZstd)),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param) ? "Dictionary" : "Plain") +
                                  std::string(to_string(std::get<1>(info.param)));
                         });

TEST(ParquetWriter, EmptyAndLongLists) {
  std::vector<std::vector<double>> lists = {{}, {}, {1.5}, {}};
  std::vector<double> long_list(100000);
  for (size_t i = 0; i < long_list.size(); ++i) long_list[i] = static_cast<double>(i) * 0.5;
  lists.push_back(long_list);
  lists.push_back({});
  for (const bool dictionary : {false, true}) {
    WriterOptions options;
    options.dictionary = dictionary;
    options.data_page_size = 1 << 16;  // the long list alone exceeds a page: pages end at rows
    ParquetWriter writer(options);
    writer.add_double_list_column("l", lists);
    Expected<std::vector<uint8_t>> bytes = writer.to_bytes();
    ASSERT_TRUE(bytes) << bytes.error();
    Expected<ParquetFile> file = ParquetFile::from_bytes(std::move(bytes).value(), "lists");
    ASSERT_TRUE(file) << file.error();
    Expected<Column> column = file->read_column("l");
    ASSERT_TRUE(column) << column.error();
    const auto offsets = column->list_offsets();
    ASSERT_EQ(offsets.size(), lists.size() + 1);
    for (size_t row = 0; row < lists.size(); ++row) {
      EXPECT_EQ(offsets[row + 1] - offsets[row], static_cast<int64_t>(lists[row].size()));
    }
    EXPECT_EQ(column->doubles()[offsets[4] + 99999], 99999 * 0.5);
    EXPECT_EQ(column->num_slots(), 100001);
  }
}

TEST(ParquetWriter, AllListsEmptyAndZeroRows) {
  ParquetWriter writer;
  writer.add_double_list_column("l", {{}, {}, {}});
  writer.add_string_column("s", {"", "", ""});
  Expected<std::vector<uint8_t>> bytes = writer.to_bytes();
  ASSERT_TRUE(bytes) << bytes.error();
  Expected<ParquetFile> file = ParquetFile::from_bytes(std::move(bytes).value(), "empty");
  ASSERT_TRUE(file) << file.error();
  Expected<Column> l = file->read_column("l");
  ASSERT_TRUE(l) << l.error();
  EXPECT_EQ(l->num_rows(), 3);
  EXPECT_EQ(l->num_slots(), 0);

  ParquetWriter none;
  none.add_double_column("d", {});
  Expected<std::vector<uint8_t>> zero = none.to_bytes();
  ASSERT_TRUE(zero) << zero.error();
  Expected<ParquetFile> zero_file = ParquetFile::from_bytes(std::move(zero).value(), "zero");
  ASSERT_TRUE(zero_file) << zero_file.error();
  EXPECT_EQ(zero_file->num_rows(), 0);
  Expected<Column> d = zero_file->read_column("d");
  ASSERT_TRUE(d) << d.error();
  EXPECT_EQ(d->num_slots(), 0);
}

TEST(ParquetWriter, SchemaAndMetadataAsPromised) {
  WriterOptions options;
  options.created_by = "jointpred test 1.0";
  options.key_value_metadata = {{"origin", std::string("unit test")}, {"empty", std::nullopt}};
  ParquetWriter writer(options);
  writer.add_string_column("s", {"b", "a", "c"});
  writer.add_double_list_column("l", {{3, -1}, {}, {2}});
  writer.add_double_column("d", {2, std::nan(""), -4});
  Expected<std::vector<uint8_t>> bytes = writer.to_bytes();
  ASSERT_TRUE(bytes) << bytes.error();
  Expected<ParquetFile> file = ParquetFile::from_bytes(std::move(bytes).value(), "meta");
  ASSERT_TRUE(file) << file.error();
  const FileMetaData& metadata = file->metadata();
  EXPECT_EQ(metadata.created_by, "jointpred test 1.0");
  ASSERT_EQ(metadata.key_value_metadata.size(), 2u);
  EXPECT_EQ(metadata.key_value_metadata[0].value, "unit test");
  EXPECT_FALSE(metadata.key_value_metadata[1].value.has_value());
  EXPECT_EQ(metadata.num_rows, 3);
  ASSERT_EQ(metadata.schema.size(), 6u);
  EXPECT_EQ(metadata.schema[1].converted_type, kConvertedUtf8);
  EXPECT_EQ(metadata.schema[1].logical_type, kLogicalString);
  EXPECT_EQ(metadata.schema[1].repetition, Repetition::kOptional);
  EXPECT_EQ(metadata.schema[2].name, "l");
  EXPECT_EQ(metadata.schema[2].converted_type, kConvertedList);
  EXPECT_EQ(metadata.schema[2].logical_type, kLogicalList);
  EXPECT_EQ(metadata.schema[3].name, "list");
  EXPECT_EQ(metadata.schema[3].repetition, Repetition::kRepeated);
  EXPECT_EQ(metadata.schema[4].name, "element");
  EXPECT_EQ(metadata.schema[4].repetition, Repetition::kOptional);
  EXPECT_EQ(metadata.column_orders, (std::vector<int32_t>{1, 1, 1}));
  const ColumnDescriptor& list = file->columns()[1];
  EXPECT_EQ(list.path, (std::vector<std::string>{"l", "list", "element"}));
  EXPECT_EQ(list.max_definition_level, 3);
  EXPECT_EQ(list.max_repetition_level, 1);

  const RowGroupMeta& group = metadata.row_groups[0];
  const Statistics& s_stats = *group.columns[0].statistics;
  EXPECT_EQ(s_stats.min_value, "a");
  EXPECT_EQ(s_stats.max_value, "c");
  EXPECT_FALSE(s_stats.min.has_value());  // deprecated min/max only for numeric types
  EXPECT_EQ(s_stats.null_count, 0);
  const Statistics& d_stats = *group.columns[2].statistics;
  double min = 0;
  double max = 0;
  ASSERT_TRUE(d_stats.min_value && d_stats.max_value && d_stats.min && d_stats.max);
  std::memcpy(&min, d_stats.min_value->data(), 8);
  std::memcpy(&max, d_stats.max_value->data(), 8);
  EXPECT_EQ(min, -4);  // NaN left out
  EXPECT_EQ(max, 2);
  EXPECT_EQ(*d_stats.min, *d_stats.min_value);
  const Statistics& l_stats = *group.columns[1].statistics;
  EXPECT_EQ(l_stats.null_count, 1);  // the empty list's entry, as parquet-mr counts it
  EXPECT_EQ(group.columns[1].num_values, 4);
  EXPECT_EQ(group.columns[0].codec, Codec::kSnappy);
}

TEST(ParquetWriter, InputErrorsNameTheColumn) {
  {
    ParquetWriter writer;
    writer.add_int64_column("a", {1, 2});
    writer.add_int64_column("b", {1});
    Expected<std::vector<uint8_t>> bytes = writer.to_bytes();
    ASSERT_FALSE(bytes);
    EXPECT_EQ(bytes.error(), "parquet writer: column 'b': 1 rows, column 'a' has 2");
  }
  {
    ParquetWriter writer;
    writer.add_int64_column("a", {1});
    writer.add_double_column("a", {1});
    EXPECT_NE(writer.to_bytes().error().find("duplicate column name"), std::string::npos);
  }
  {
    ParquetWriter writer;
    writer.add_string_column("s", {"fine", std::string("\xff", 1)});
    EXPECT_EQ(writer.to_bytes().error(), "parquet writer: column 's': invalid UTF-8 in row 1");
  }
  {
    WriterOptions options;
    options.codec = Codec::kLz4;
    ParquetWriter writer(options);
    writer.add_double_column("d", {1});
    EXPECT_NE(writer.to_bytes().error().find("unsupported codec LZ4"), std::string::npos);
  }
}

TEST(ParquetWriter, WriteGoesToDiskAtomically) {
  const std::filesystem::path dir = jp::testing::make_temp_dir("jp-writer");
  const std::filesystem::path path = dir / "out.parquet";
  ParquetWriter writer;
  writer.add_double_column("d", {1.25, 2.5});
  ASSERT_TRUE(writer.write(path).is_ok());
  Expected<ParquetFile> file = ParquetFile::open(path);
  ASSERT_TRUE(file) << file.error();
  EXPECT_EQ(file->read_column("d")->doubles()[1], 2.5);
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename(), "out.parquet");  // no temporary left behind
  }
  Status failed = writer.write(dir / "missing" / "out.parquet");
  EXPECT_FALSE(failed.is_ok());
}

}  // namespace
}  // namespace jp::io
