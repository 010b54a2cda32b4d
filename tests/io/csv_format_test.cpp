// CSV formatting (parquet-cat's conventions), metadata description and UTF-8 validation.
#include "jp/io/csv_format.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "jp/io/metadata_format.h"
#include "jp/io/parquet_writer.h"
#include "jp/io/utf8.h"

namespace jp::io {
namespace {

ParquetFile write_and_open(const ParquetWriter& writer) {
  Expected<std::vector<uint8_t>> bytes = writer.to_bytes();
  EXPECT_TRUE(bytes) << bytes.error();
  Expected<ParquetFile> file = ParquetFile::from_bytes(std::move(bytes).value(), "t.parquet");
  EXPECT_TRUE(file) << file.error();
  return std::move(file).value();
}

std::string csv_of(const ParquetFile& file, const std::vector<std::string>& columns = {}) {
  std::string text;
  Status status = write_csv(file, columns, [&](std::string_view piece) { text += piece; });
  EXPECT_TRUE(status.is_ok()) << status.message();
  return text;
}

TEST(CsvFormat, FormatsEveryTypeAsParquetCatPrints) {
  ParquetWriter writer;
  writer.add_bool_column("b", {1, 0});
  writer.add_int32_column("i", {-7, 2147483647});
  writer.add_int64_column("l", {std::numeric_limits<int64_t>::min(), 315986559459579010});
  writer.add_double_column("d", {0.1, 3.1598655945957901e+17});
  writer.add_string_column("s", {"plain", "a,\"b\"\nc"});
  writer.add_double_list_column("p", {{1.5, -0.25}, {}});
  const ParquetFile file = write_and_open(writer);
  EXPECT_EQ(csv_of(file),
            "b,i,l,d,s,p\n"
            "true,-7,-9223372036854775808,0.10000000000000001,plain,[1.5;-0.25]\n"
            "false,2147483647,315986559459579010,3.1598655945957901e+17,\"a,\"\"b\"\"\nc\",[]\n");
  EXPECT_EQ(csv_of(file, {"s", "b"}), "s,b\nplain,true\n\"a,\"\"b\"\"\nc\",false\n");
}

TEST(CsvFormat, UnknownColumnIsNamed) {
  ParquetWriter writer;
  writer.add_bool_column("b", {1});
  const ParquetFile file = write_and_open(writer);
  Status status = write_csv(file, {"b", "missing"}, [](std::string_view) {});
  ASSERT_FALSE(status.is_ok());
  EXPECT_EQ(status.message(), "t.parquet: no column 'missing'");
}

TEST(CsvFormat, DoublesFloatsAndSpecialValuesMatchPrintf) {
  Column column;
  column.descriptor_.type = PhysicalType::kDouble;
  const std::vector<double> values = {-0.0,
                                      1e-310,
                                      123456789012345678.0,
                                      -436.08988329375012,
                                      std::numeric_limits<double>::infinity(),
                                      5e-324,
                                      2.5};
  column.double_values_ = values;
  column.num_slots_ = static_cast<int64_t>(values.size());
  for (size_t i = 0; i < values.size(); ++i) {
    std::string text;
    append_slot_text(column, static_cast<int64_t>(i), &text);
    char expected[64];
    std::snprintf(expected, sizeof(expected), "%.17g", values[i]);
    EXPECT_EQ(text, expected);
  }
  Column floats;
  floats.descriptor_.type = PhysicalType::kFloat;
  floats.float_values_ = {0.1f, -3.4e38f, 1e-45f};
  floats.num_slots_ = 3;
  for (size_t i = 0; i < 3; ++i) {
    std::string text;
    append_slot_text(floats, static_cast<int64_t>(i), &text);
    char expected[64];
    std::snprintf(expected, sizeof(expected), "%.9g", static_cast<double>(floats.float_values_[i]));
    EXPECT_EQ(text, expected);
  }
}

TEST(CsvFormat, NullsAreEmptyAndUnsignedColumnsPrintUnsigned) {
  Column column;
  column.descriptor_.type = PhysicalType::kInt64;
  column.descriptor_.converted_type = 14;  // UINT_64
  column.int64_values_ = {-1, 0};
  column.validity_ = {1, 0};
  column.num_slots_ = 2;
  std::string text;
  append_csv_cell(column, 0, &text);
  text += '|';
  append_csv_cell(column, 1, &text);
  EXPECT_EQ(text, "18446744073709551615|");
}

TEST(CsvFormat, QuotesOnlyWhenNeeded) {
  std::string out;
  append_csv_field("simple", &out);
  out += '|';
  append_csv_field("with,comma", &out);
  out += '|';
  append_csv_field("cr\rhere", &out);
  out += '|';
  append_csv_field("", &out);
  EXPECT_EQ(out, "simple|\"with,comma\"|\"cr\rhere\"|");
}

TEST(MetadataFormat, DescribesSchemaChunksAndPages) {
  WriterOptions options;
  options.dictionary = true;
  options.created_by = "writer under test";
  ParquetWriter writer(options);
  writer.add_string_column("city", {"austin", "austin"});
  writer.add_double_list_column("l", {{1}, {}});
  const ParquetFile file = write_and_open(writer);
  Expected<std::string> text = format_metadata(file);
  ASSERT_TRUE(text) << text.error();
  for (const char* expected :
       {"created_by: writer under test\n", "version: 1\n", "num_rows: 2\n",
        "    city: BYTE_ARRAY OPTIONAL converted_type UTF8 logical_type STRING\n",
        "    l (group, 1 children) OPTIONAL converted_type LIST logical_type LIST\n",
        "      list (group, 1 children) REPEATED\n", "        element: DOUBLE OPTIONAL\n",
        "  column city: BYTE_ARRAY, codec SNAPPY, encodings PLAIN,RLE,RLE_DICTIONARY, num_values 2",
        "  column l.list.element: DOUBLE", ": DICTIONARY_PAGE, header ",
        ", encoding RLE_DICTIONARY, num_values 2\n"}) {
    EXPECT_NE(text->find(expected), std::string::npos) << "missing: " << expected << "\n" << *text;
  }
}

TEST(Utf8, AcceptsValidAndRejectsInvalid) {
  EXPECT_TRUE(is_valid_utf8(""));
  EXPECT_TRUE(is_valid_utf8("plain ascii text that is longer than eight bytes"));
  EXPECT_TRUE(is_valid_utf8("Zürich €  \xf0\x9f\x9a\x97"));
  EXPECT_FALSE(is_valid_utf8("\xc3"));              // truncated
  EXPECT_FALSE(is_valid_utf8("\xc0\xaf"));          // overlong
  EXPECT_FALSE(is_valid_utf8("\xed\xa0\x80"));      // surrogate
  EXPECT_FALSE(is_valid_utf8("\xf4\x90\x80\x80"));  // above U+10FFFF
  EXPECT_FALSE(is_valid_utf8("abcdefgh\x80"));      // stray continuation
  EXPECT_FALSE(is_valid_utf8("\xff"));
}

}  // namespace
}  // namespace jp::io
