// Real AV2 scenario files (../shared/data/av2): every cell equals the golden CSV dump
// (../shared/golden/parquet), formatted the way parquet-cat prints it, and the footer, column
// chunks and page headers agree with the independent dump in ../shared/golden/parquet-meta.
// Both writers occur: pyarrow 7 (dictionary pages) and fastparquet (PLAIN pages with eight
// trailing bytes).
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "jp/core/file_util.h"
#include "jp/io/csv_format.h"
#include "jp/io/parquet_reader.h"
#include "support/shared_dir.h"

namespace jp::io {
namespace {

struct Scenario {
  std::string id;
  std::filesystem::path parquet;
  std::filesystem::path golden_csv;
  std::filesystem::path golden_meta;
};

std::vector<Scenario> scenarios() {
  std::vector<Scenario> result;
  const auto shared = jp::testing::shared_dir();
  if (!shared) return result;
  for (const auto& dir : jp::testing::shared_scenario_dirs()) {
    const std::string id = dir.filename().string();
    Scenario scenario{id, dir / ("scenario_" + id + ".parquet"),
                      *shared / "golden" / "parquet" / ("scenario_" + id + ".csv"),
                      *shared / "golden" / "parquet-meta" / ("scenario_" + id + ".metadata.json")};
    if (std::filesystem::exists(scenario.parquet)) result.push_back(std::move(scenario));
  }
  return result;
}

// Splits one CSV record (quotes per RFC 4180; the golden files need none, but be exact).
std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        fields.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        fields.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  return fields;
}

TEST(ParquetGolden, EveryCellEqualsTheGoldenCsv) {
  JP_REQUIRE_SHARED();
  const std::vector<Scenario> all = scenarios();
  ASSERT_FALSE(all.empty()) << "no scenario files under shared/data/av2";
  for (const Scenario& scenario : all) {
    SCOPED_TRACE(scenario.id);
    Expected<ParquetFile> file = ParquetFile::open(scenario.parquet);
    ASSERT_TRUE(file) << file.error();
    std::vector<Column> columns;
    for (size_t c = 0; c < file->columns().size(); ++c) {
      Expected<Column> column = file->read_column(static_cast<int>(c));
      ASSERT_TRUE(column) << column.error();
      columns.push_back(std::move(column).value());
    }
    std::ifstream golden(scenario.golden_csv);
    ASSERT_TRUE(golden) << scenario.golden_csv;
    std::string line;
    ASSERT_TRUE(std::getline(golden, line));
    const std::vector<std::string> header = split_csv_line(line);
    ASSERT_EQ(header.size(), columns.size());
    for (size_t c = 0; c < columns.size(); ++c) EXPECT_EQ(header[c], columns[c].name());
    int64_t row = 0;
    int mismatches = 0;
    std::string cell;
    while (std::getline(golden, line)) {
      const std::vector<std::string> fields = split_csv_line(line);
      ASSERT_EQ(fields.size(), columns.size()) << "row " << row;
      ASSERT_LT(row, file->num_rows());
      for (size_t c = 0; c < columns.size(); ++c) {
        cell.clear();
        append_slot_text(columns[c], row, &cell);
        if (cell != fields[c] && ++mismatches <= 10) {
          ADD_FAILURE() << "row " << row << " column " << columns[c].name() << ": got " << cell
                        << ", golden " << fields[c];
        }
      }
      ++row;
    }
    EXPECT_EQ(row, file->num_rows());
    EXPECT_EQ(mismatches, 0);
  }
}

TEST(ParquetGolden, ParquetCatOutputIsByteIdentical) {
  JP_REQUIRE_SHARED();
  for (const Scenario& scenario : scenarios()) {
    SCOPED_TRACE(scenario.id);
    Expected<ParquetFile> file = ParquetFile::open(scenario.parquet);
    ASSERT_TRUE(file) << file.error();
    std::string csv;
    Status status = write_csv(*file, {}, [&](std::string_view piece) { csv += piece; });
    ASSERT_TRUE(status.is_ok()) << status.message();
    Expected<std::string> golden = read_file_text(scenario.golden_csv);
    ASSERT_TRUE(golden) << golden.error();
    EXPECT_TRUE(csv == *golden) << "CSV differs from " << scenario.golden_csv;
  }
}

TEST(ParquetGolden, BothWritersArePresent) {
  JP_REQUIRE_SHARED();
  int fastparquet = 0;
  int pyarrow = 0;
  for (const Scenario& scenario : scenarios()) {
    Expected<ParquetFile> file = ParquetFile::open(scenario.parquet);
    ASSERT_TRUE(file) << file.error();
    const std::string created_by = file->metadata().created_by.value_or("");
    fastparquet += created_by.find("fastparquet") != std::string::npos;
    pyarrow += created_by.find("parquet-cpp-arrow") != std::string::npos;
  }
  EXPECT_GE(fastparquet, 1);
  EXPECT_GE(pyarrow, 1);
}

int64_t json_num_values(const nlohmann::json& page) {
  if (page.contains("data_page_header")) return page["data_page_header"]["num_values"];
  return page["dictionary_page_header"]["field_1"];
}

TEST(ParquetGolden, PageStructureMatchesTheMetadataDump) {
  JP_REQUIRE_SHARED();
  for (const Scenario& scenario : scenarios()) {
    SCOPED_TRACE(scenario.id);
    Expected<ParquetFile> file = ParquetFile::open(scenario.parquet);
    ASSERT_TRUE(file) << file.error();
    Expected<std::string> text = read_file_text(scenario.golden_meta);
    ASSERT_TRUE(text) << text.error();
    const nlohmann::json meta = nlohmann::json::parse(*text);
    EXPECT_EQ(file->file_size(), meta["file_size_bytes"].get<int64_t>());
    const nlohmann::json& fm = meta["file_metadata"];
    EXPECT_EQ(file->metadata().version, fm["version"].get<int>());
    EXPECT_EQ(file->num_rows(), fm["num_rows"].get<int64_t>());
    EXPECT_EQ(file->metadata().created_by, fm["created_by"].get<std::string>());
    EXPECT_EQ(file->metadata().schema.size(), fm["schema"].size());

    // Column chunks.
    const nlohmann::json& chunks = fm["row_groups"][0]["columns"];
    ASSERT_EQ(chunks.size(), file->columns().size());
    for (size_t c = 0; c < chunks.size(); ++c) {
      const nlohmann::json& expected = chunks[c]["meta_data"];
      const ColumnChunkMeta& got = file->metadata().row_groups[0].columns[c];
      SCOPED_TRACE(expected["path_in_schema"][0].get<std::string>());
      EXPECT_EQ(got.data_page_offset, expected["data_page_offset"].get<int64_t>());
      EXPECT_EQ(got.dictionary_page_offset.has_value(),
                expected.contains("dictionary_page_offset"));
      if (got.dictionary_page_offset) {
        EXPECT_EQ(*got.dictionary_page_offset, expected["dictionary_page_offset"].get<int64_t>());
      }
      EXPECT_EQ(got.num_values, expected["num_values"].get<int64_t>());
      EXPECT_EQ(got.total_compressed_size, expected["total_compressed_size"].get<int64_t>());
      EXPECT_EQ(got.total_uncompressed_size, expected["total_uncompressed_size"].get<int64_t>());
      EXPECT_EQ(got.file_offset, chunks[c]["file_offset"].get<int64_t>());
      EXPECT_EQ(std::string(to_string(got.codec)), expected["codec"].get<std::string>());
      ASSERT_EQ(got.encodings.size(), expected["encodings"].size());
      for (size_t e = 0; e < got.encodings.size(); ++e) {
        EXPECT_EQ(std::string(to_string(got.encodings[e])), expected["encodings"][e]);
      }
      // Deprecated min/max of DOUBLE columns hold the PLAIN bytes of the extremes.
      if (got.type == PhysicalType::kDouble && expected["statistics"].contains("max")) {
        ASSERT_TRUE(got.statistics && got.statistics->max && got.statistics->max->size() == 8);
        double max = 0;
        std::memcpy(&max, got.statistics->max->data(), 8);
        EXPECT_EQ(max, expected["statistics"]["max"].get<double>());
      }
    }

    // Every page header, in file order per column.
    std::map<std::string, std::vector<const nlohmann::json*>> expected_pages;
    for (const nlohmann::json& page : meta["pages"]) {
      expected_pages[page["column"].get<std::string>()].push_back(&page);
    }
    for (size_t c = 0; c < file->columns().size(); ++c) {
      const std::string& name = file->columns()[c].name;
      SCOPED_TRACE(name);
      Expected<std::vector<ParquetFile::PageInfo>> pages = file->page_infos(0, static_cast<int>(c));
      ASSERT_TRUE(pages) << pages.error();
      const auto& expected = expected_pages[name];
      ASSERT_EQ(pages->size(), expected.size());
      for (size_t p = 0; p < expected.size(); ++p) {
        const nlohmann::json& page = *expected[p];
        const ParquetFile::PageInfo& got = (*pages)[p];
        EXPECT_EQ(got.offset, page["header_offset"].get<int64_t>());
        EXPECT_EQ(got.header_size, page["header_length"].get<int32_t>());
        EXPECT_EQ(std::string(to_string(got.type)), page["page_type"].get<std::string>());
        EXPECT_EQ(got.uncompressed_size, page["uncompressed_page_size"].get<int32_t>());
        EXPECT_EQ(got.compressed_size, page["compressed_page_size"].get<int32_t>());
        EXPECT_EQ(got.num_values, json_num_values(page));
        if (page.contains("data_page_header")) {
          EXPECT_EQ(std::string(to_string(got.encoding)),
                    page["data_page_header"]["encoding"].get<std::string>());
        }
      }
    }
  }
}

}  // namespace
}  // namespace jp::io
