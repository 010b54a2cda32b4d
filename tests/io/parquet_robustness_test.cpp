// Damaged input: every shared real file (and a file our writer produced, so this also runs
// without ../shared) truncated at many offsets and with bytes flipped at many positions. Each
// case must either decode or fail with a one-line Expected error that names the file: never
// crash, throw, hang or allocate absurdly (the fuzzer, fuzz/fuzz_parquet.cpp, explores the
// same property at random).
#include <gtest/gtest.h>

#include <cstring>

#include "jp/core/file_util.h"
#include "jp/io/parquet_reader.h"
#include "jp/io/parquet_writer.h"
#include "support/shared_dir.h"

namespace jp::io {
namespace {

struct Outcome {
  int cases = 0;
  int opened = 0;
  int columns_decoded = 0;
  int column_errors = 0;
};

void expect_error_names_file(const std::string& error, const std::string& name,
                             const std::string& what) {
  EXPECT_EQ(error.rfind(name + ": ", 0), 0u) << what << ": " << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << what << ": " << error;
}

void check_case(std::vector<uint8_t> bytes, const std::string& name, const std::string& what,
                Outcome* outcome) {
  ++outcome->cases;
  Expected<ParquetFile> file = ParquetFile::from_bytes(std::move(bytes), name);
  if (!file) {
    expect_error_names_file(file.error(), name, what);
    return;
  }
  ++outcome->opened;
  for (size_t c = 0; c < file->columns().size(); ++c) {
    Expected<Column> column = file->read_column(static_cast<int>(c));
    if (column) {
      ++outcome->columns_decoded;
      EXPECT_EQ(column->num_rows(), file->num_rows()) << what;
    } else {
      ++outcome->column_errors;
      expect_error_names_file(column.error(), name, what);
    }
    for (size_t group = 0; group < file->metadata().row_groups.size(); ++group) {
      Expected<std::vector<ParquetFile::PageInfo>> pages =
          file->page_infos(static_cast<int>(group), static_cast<int>(c));
      if (!pages) expect_error_names_file(pages.error(), name, what);
    }
  }
}

// Truncations at every 997th offset and at each of the last 300; byte flips at ~1200 spread
// positions plus every 5th byte of the footer, with varying masks (deterministic).
Outcome damage(const std::vector<uint8_t>& original, const std::string& name) {
  Outcome outcome;
  const size_t size = original.size();
  for (size_t length = 0; length < size; length += 997) {
    check_case(std::vector<uint8_t>(original.begin(), original.begin() + length), name,
               "truncated to " + std::to_string(length), &outcome);
  }
  for (size_t length = size > 300 ? size - 300 : 0; length < size; ++length) {
    check_case(std::vector<uint8_t>(original.begin(), original.begin() + length), name,
               "truncated to " + std::to_string(length), &outcome);
  }
  static constexpr uint8_t kMasks[] = {0xff, 0x01, 0x80, 0x10, 0x7f, 0x04};
  std::vector<size_t> positions;
  const size_t step = std::max<size_t>(1, size / 1200);
  for (size_t i = 0; i * step < size; ++i) positions.push_back(i * step + (i * 13) % step);
  uint32_t footer_length = 0;
  std::memcpy(&footer_length, original.data() + size - 8, 4);
  for (size_t p = size - 8 - std::min<size_t>(footer_length, size - 8); p < size; p += 5) {
    positions.push_back(p);
  }
  size_t mask_index = 0;
  for (const size_t position : positions) {
    if (position >= size) continue;
    std::vector<uint8_t> flipped = original;
    const uint8_t mask = kMasks[mask_index++ % std::size(kMasks)];
    flipped[position] ^= mask;
    check_case(std::move(flipped), name,
               "byte " + std::to_string(position) + " ^ " + std::to_string(mask), &outcome);
  }
  return outcome;
}

TEST(ParquetRobustness, DamagedRealFilesFailCleanly) {
  JP_REQUIRE_SHARED();
  int files = 0;
  for (const auto& dir : jp::testing::shared_scenario_dirs()) {
    const std::string id = dir.filename().string();
    const std::filesystem::path path = dir / ("scenario_" + id + ".parquet");
    Expected<std::vector<uint8_t>> bytes = read_file_bytes(path);
    ASSERT_TRUE(bytes) << bytes.error();
    const std::string name = "scenario_" + id + ".parquet";
    const Outcome outcome = damage(*bytes, name);
    ++files;
    // Sanity: the damage reached the decoders, not only the footer check.
    EXPECT_GT(outcome.opened, 100) << name;
    EXPECT_GT(outcome.columns_decoded, 100) << name;
    EXPECT_GT(outcome.column_errors, 10) << name;
  }
  EXPECT_GT(files, 0);
}

TEST(ParquetRobustness, DamagedWriterFilesFailCleanly) {
  for (const bool dictionary : {false, true}) {
    WriterOptions options;
    options.dictionary = dictionary;
    options.row_group_size = 300;
    ParquetWriter writer(options);
    std::vector<double> doubles;
    std::vector<std::string> strings;
    std::vector<std::vector<double>> lists;
    std::vector<int64_t> ints;
    for (int row = 0; row < 700; ++row) {
      doubles.push_back(row * 0.37);
      strings.push_back("track_" + std::to_string(row % 23));
      lists.push_back(std::vector<double>(static_cast<size_t>(row % 5), row * 1.5));
      ints.push_back(row % 110);
    }
    writer.add_double_column("x", doubles);
    writer.add_string_column("id", strings);
    writer.add_double_list_column("l", lists);
    writer.add_int64_column("t", ints);
    Expected<std::vector<uint8_t>> bytes = writer.to_bytes();
    ASSERT_TRUE(bytes) << bytes.error();
    const Outcome outcome = damage(*bytes, "written.parquet");
    EXPECT_GT(outcome.columns_decoded, 100);
    EXPECT_GT(outcome.column_errors, 10);
  }
}

}  // namespace
}  // namespace jp::io
