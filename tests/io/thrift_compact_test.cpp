// Thrift compact protocol: round trips through writer and reader, the encodings the spec
// fixes (zigzag varints, field-id deltas, long list headers), skipping unknown fields of every
// wire type, and the strictness limits (depth, sizes vs remaining bytes, overlong varints).
#include <gtest/gtest.h>

#include <limits>

#include "jp/io/thrift_compact_reader.h"
#include "jp/io/thrift_compact_writer.h"

namespace jp::io {
namespace {

using Field = ThriftCompactReader::Field;

TEST(ThriftCompact, RoundTripsScalarsAndStrings) {
  ThriftCompactWriter writer;
  writer.begin_struct();
  writer.field_i32(1, -5);
  writer.field_i64(2, std::numeric_limits<int64_t>::min());
  writer.field_binary(3, "hello");
  writer.field_bool(4, true);
  writer.field_bool(5, false);
  writer.field_i16(40, -300);  // delta > 15: long field header
  writer.field_i32(41, std::numeric_limits<int32_t>::max());
  writer.end_struct();

  ThriftCompactReader reader(writer.bytes());
  reader.begin_struct("Test");
  Field field;
  std::vector<int> ids;
  while (reader.next_field(&field)) {
    ids.push_back(field.id);
    switch (field.id) {
      case 1:
        EXPECT_EQ(reader.read_i32(field), -5);
        break;
      case 2:
        EXPECT_EQ(reader.read_i64(field), std::numeric_limits<int64_t>::min());
        break;
      case 3:
        EXPECT_EQ(reader.read_binary(field), "hello");
        break;
      case 4:
        EXPECT_TRUE(reader.read_bool(field));
        break;
      case 5:
        EXPECT_FALSE(reader.read_bool(field));
        break;
      case 40:
        EXPECT_EQ(reader.read_i16(field), -300);
        break;
      case 41:
        EXPECT_EQ(reader.read_i32(field), std::numeric_limits<int32_t>::max());
        break;
      default:
        ADD_FAILURE() << "unexpected field " << field.id;
    }
  }
  reader.end_struct();
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_EQ(ids, (std::vector<int>{1, 2, 3, 4, 5, 40, 41}));
  EXPECT_EQ(reader.position(), writer.bytes().size());
}

TEST(ThriftCompact, EncodesAsTheSpecSays) {
  ThriftCompactWriter writer;
  writer.begin_struct();
  writer.field_i32(1, 1);    // header 0x15, zigzag(1) = 2
  writer.field_i32(2, -1);   // header 0x15, zigzag(-1) = 1
  writer.field_i64(3, 300);  // header 0x16, zigzag(300) = 600 = 0xd8 0x04
  writer.end_struct();
  EXPECT_EQ(writer.bytes(), (std::vector<uint8_t>{0x15, 0x02, 0x15, 0x01, 0x16, 0xd8, 0x04, 0x00}));
}

TEST(ThriftCompact, ListsShortAndLong) {
  ThriftCompactWriter writer;
  writer.begin_struct();
  writer.field_list_begin(1, ThriftType::kI32, 3);
  for (int v : {7, -8, 9}) writer.i32_value(v);
  writer.field_list_begin(2, ThriftType::kBinary, 20);  // size >= 15: varint size follows
  for (int i = 0; i < 20; ++i) writer.binary_value(std::string(1, static_cast<char>('a' + i)));
  writer.end_struct();
  EXPECT_EQ(writer.bytes()[1], 0x35);  // size 3, element type i32

  ThriftCompactReader reader(writer.bytes());
  reader.begin_struct("Test");
  Field field;
  ASSERT_TRUE(reader.next_field(&field));
  ASSERT_EQ(reader.read_list(field, ThriftType::kI32), 3u);
  EXPECT_EQ(reader.read_i32_value(), 7);
  EXPECT_EQ(reader.read_i32_value(), -8);
  EXPECT_EQ(reader.read_i32_value(), 9);
  ASSERT_TRUE(reader.next_field(&field));
  ASSERT_EQ(reader.read_list(field, ThriftType::kBinary), 20u);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(reader.read_binary_value(), std::string(1, static_cast<char>('a' + i)));
  }
  EXPECT_FALSE(reader.next_field(&field));
  reader.end_struct();
  EXPECT_TRUE(reader.ok()) << reader.error();
}

TEST(ThriftCompact, SkipsUnknownFieldsOfEveryType) {
  ThriftCompactWriter writer;
  writer.begin_struct();
  writer.field_bool(1, true);
  writer.field_header(2, ThriftType::kByte);
  writer.raw_byte(0x7f);
  writer.field_i16(3, 12);
  writer.field_i32(4, 123456);
  writer.field_i64(5, -1234567890123);
  writer.field_header(6, ThriftType::kDouble);
  for (int i = 0; i < 8; ++i) writer.raw_byte(0x40);
  writer.field_binary(7, "skip me");
  writer.field_list_begin(8, ThriftType::kStruct, 2);
  for (int i = 0; i < 2; ++i) {
    writer.begin_struct();
    writer.field_i32(1, i);
    writer.field_list_begin(2, ThriftType::kBoolTrue, 3);
    writer.raw_byte(1);
    writer.raw_byte(2);
    writer.raw_byte(0);
    writer.end_struct();
  }
  writer.field_header(9, ThriftType::kMap);  // map<i32, binary> of 2 entries
  writer.varint(2);
  writer.raw_byte(0x58);
  writer.i32_value(1);
  writer.binary_value("one");
  writer.i32_value(2);
  writer.binary_value("two");
  writer.field_header(10, ThriftType::kSet);
  writer.list_header(ThriftType::kI64, 2);
  writer.i64_value(1);
  writer.i64_value(2);
  writer.field_header(11, ThriftType::kUuid);
  for (int i = 0; i < 16; ++i) writer.raw_byte(static_cast<uint8_t>(i));
  writer.field_struct_begin(12);
  writer.field_struct_begin(1);
  writer.field_binary(1, "nested");
  writer.end_struct();
  writer.end_struct();
  writer.field_header(13, ThriftType::kMap);  // empty map: a single zero byte
  writer.varint(0);
  writer.field_i32(99, 42);  // the one field we read
  writer.end_struct();

  ThriftCompactReader reader(writer.bytes());
  reader.begin_struct("Test");
  Field field;
  int32_t value = 0;
  while (reader.next_field(&field)) {
    if (field.id == 99) {
      value = reader.read_i32(field);
    } else {
      reader.skip(field.type);
    }
  }
  reader.end_struct();
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_EQ(value, 42);
  EXPECT_EQ(reader.position(), writer.bytes().size());
}

TEST(ThriftCompact, WrongWireTypeIsAnError) {
  ThriftCompactWriter writer;
  writer.begin_struct();
  writer.field_binary(1, "not a number");
  writer.end_struct();
  ThriftCompactReader reader(writer.bytes());
  reader.begin_struct("Thing");
  Field field;
  ASSERT_TRUE(reader.next_field(&field));
  EXPECT_EQ(reader.read_i32(field), 0);
  EXPECT_FALSE(reader.ok());
  EXPECT_EQ(reader.error(), "Thing field 1: wire type binary, expected i32");
  EXPECT_FALSE(reader.next_field(&field));  // sticky: loops end
}

TEST(ThriftCompact, ListLargerThanRemainingBytesIsRejectedBeforeAllocation) {
  ThriftCompactWriter writer;
  writer.begin_struct();
  writer.field_list_begin(1, ThriftType::kStruct, 1000000000);
  writer.end_struct();
  ThriftCompactReader reader(writer.bytes());
  reader.begin_struct("Test");
  Field field;
  ASSERT_TRUE(reader.next_field(&field));
  EXPECT_EQ(reader.read_list(field, ThriftType::kStruct), 0u);
  EXPECT_FALSE(reader.ok());
  EXPECT_NE(reader.error().find("1000000000 elements"), std::string::npos) << reader.error();
}

TEST(ThriftCompact, DoubleListNeedsEightBytesPerElement) {
  ThriftCompactWriter writer;
  writer.list_header(ThriftType::kDouble, 4);
  for (int i = 0; i < 16; ++i) writer.raw_byte(0);  // room for 2 doubles, not 4
  ThriftCompactReader reader(writer.bytes());
  EXPECT_EQ(reader.read_list_header().size, 0u);
  EXPECT_FALSE(reader.ok());
}

TEST(ThriftCompact, BinaryLongerThanDataIsAnError) {
  ThriftCompactWriter writer;
  writer.varint(1000);
  writer.raw_byte('x');
  ThriftCompactReader reader(writer.bytes());
  EXPECT_TRUE(reader.read_binary_value().empty());
  EXPECT_FALSE(reader.ok());
}

TEST(ThriftCompact, OverlongVarintIsAnError) {
  const std::vector<uint8_t> bytes(12, 0xff);
  ThriftCompactReader reader(bytes);
  reader.read_i64_value();
  EXPECT_FALSE(reader.ok());
  EXPECT_NE(reader.error().find("varint too long"), std::string::npos);
}

TEST(ThriftCompact, I32OutOfRangeIsAnError) {
  ThriftCompactWriter writer;
  writer.i64_value(int64_t{1} << 40);
  ThriftCompactReader reader(writer.bytes());
  reader.read_i32_value();
  EXPECT_FALSE(reader.ok());
}

TEST(ThriftCompact, DeepNestingIsBounded) {
  // 10000 nested structs would overflow a naive recursive skipper.
  std::vector<uint8_t> bytes;
  for (int i = 0; i < 10000; ++i) bytes.push_back(0x1c);  // field delta 1, type struct
  ThriftCompactReader reader(bytes);
  reader.begin_struct("Outer");
  ThriftCompactReader::Field field;
  while (reader.next_field(&field)) reader.skip(field.type);
  reader.end_struct();
  EXPECT_FALSE(reader.ok());
  EXPECT_NE(reader.error().find("nested too deeply"), std::string::npos) << reader.error();
}

TEST(ThriftCompact, TruncatedInputNeverReadsPastTheEnd) {
  ThriftCompactWriter writer;
  writer.begin_struct();
  writer.field_binary(1, "abcdefgh");
  writer.field_list_begin(2, ThriftType::kI64, 3);
  for (int i = 0; i < 3; ++i) writer.i64_value(1 << 20);
  writer.end_struct();
  const std::vector<uint8_t> full = writer.bytes();
  for (size_t length = 0; length < full.size(); ++length) {
    const std::vector<uint8_t> prefix(full.begin(), full.begin() + length);
    ThriftCompactReader reader(prefix);
    reader.begin_struct("Test");
    ThriftCompactReader::Field field;
    while (reader.next_field(&field)) reader.skip(field.type);
    reader.end_struct();
    EXPECT_FALSE(reader.ok()) << "prefix of " << length << " bytes";
  }
}

TEST(ThriftCompact, InvalidWireTypeIsAnError) {
  const std::vector<uint8_t> bytes = {0x1e};  // field delta 1, type 14 (undefined)
  ThriftCompactReader reader(bytes);
  reader.begin_struct("Test");
  ThriftCompactReader::Field field;
  EXPECT_FALSE(reader.next_field(&field));
  EXPECT_FALSE(reader.ok());
}

}  // namespace
}  // namespace jp::io
