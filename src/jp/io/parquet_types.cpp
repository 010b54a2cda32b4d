#include "jp/io/parquet_types.h"

#include <array>

namespace jp::io {

namespace {

template <size_t N>
std::string_view lookup(const std::array<std::string_view, N>& names, int32_t value) {
  if (value < 0 || static_cast<size_t>(value) >= N || names[value].empty()) return "UNKNOWN";
  return names[value];
}

}  // namespace

std::string_view to_string(PhysicalType type) {
  static constexpr std::array<std::string_view, 8> kNames = {
      "BOOLEAN", "INT32",  "INT64",      "INT96",
      "FLOAT",   "DOUBLE", "BYTE_ARRAY", "FIXED_LEN_BYTE_ARRAY"};
  return lookup(kNames, static_cast<int32_t>(type));
}

std::string_view to_string(Repetition repetition) {
  static constexpr std::array<std::string_view, 3> kNames = {"REQUIRED", "OPTIONAL", "REPEATED"};
  return lookup(kNames, static_cast<int32_t>(repetition));
}

std::string_view to_string(Codec codec) {
  static constexpr std::array<std::string_view, 8> kNames = {
      "UNCOMPRESSED", "SNAPPY", "GZIP", "LZO", "BROTLI", "LZ4", "ZSTD", "LZ4_RAW"};
  return lookup(kNames, static_cast<int32_t>(codec));
}

std::string_view to_string(Encoding encoding) {
  static constexpr std::array<std::string_view, 10> kNames = {"PLAIN",
                                                              "",
                                                              "PLAIN_DICTIONARY",
                                                              "RLE",
                                                              "BIT_PACKED",
                                                              "DELTA_BINARY_PACKED",
                                                              "DELTA_LENGTH_BYTE_ARRAY",
                                                              "DELTA_BYTE_ARRAY",
                                                              "RLE_DICTIONARY",
                                                              "BYTE_STREAM_SPLIT"};
  return lookup(kNames, static_cast<int32_t>(encoding));
}

std::string_view to_string(PageType type) {
  static constexpr std::array<std::string_view, 4> kNames = {"DATA_PAGE", "INDEX_PAGE",
                                                             "DICTIONARY_PAGE", "DATA_PAGE_V2"};
  return lookup(kNames, static_cast<int32_t>(type));
}

std::string_view converted_type_name(int32_t converted_type) {
  static constexpr std::array<std::string_view, 22> kNames = {"UTF8",
                                                              "MAP",
                                                              "MAP_KEY_VALUE",
                                                              "LIST",
                                                              "ENUM",
                                                              "DECIMAL",
                                                              "DATE",
                                                              "TIME_MILLIS",
                                                              "TIME_MICROS",
                                                              "TIMESTAMP_MILLIS",
                                                              "TIMESTAMP_MICROS",
                                                              "UINT_8",
                                                              "UINT_16",
                                                              "UINT_32",
                                                              "UINT_64",
                                                              "INT_8",
                                                              "INT_16",
                                                              "INT_32",
                                                              "INT_64",
                                                              "JSON",
                                                              "BSON",
                                                              "INTERVAL"};
  return lookup(kNames, converted_type);
}

std::string_view logical_type_name(int32_t logical_type) {
  static constexpr std::array<std::string_view, 19> kNames = {
      "",     "STRING",    "MAP",     "LIST",     "ENUM",     "DECIMAL", "DATE",
      "TIME", "TIMESTAMP", "",        "INTEGER",  "UNKNOWN",  "JSON",    "BSON",
      "UUID", "FLOAT16",   "VARIANT", "GEOMETRY", "GEOGRAPHY"};
  return lookup(kNames, logical_type);
}

}  // namespace jp::io
