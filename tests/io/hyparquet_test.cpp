// Files our writer produces must be readable by an independent standard reader: the npm
// package hyparquet (pure JavaScript; hyparquet-compressors adds Snappy/Zstd variants), run by
// tests/io/read_with_hyparquet.mjs under node.
//
// scripts/setup installs hyparquet into <build>/npm; JP_HYPARQUET_DIR names another folder
// whose node_modules holds it. Without it (or without node) the test skips.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>

#include "jp/io/parquet_writer.h"
#include "support/shared_dir.h"

#ifndef JP_IO_TEST_DIR
#error "JP_IO_TEST_DIR must point at tests/io"
#endif

namespace jp::io {
namespace {

std::string shell_quote(const std::string& text) {
  std::string quoted = "'";
  for (const char c : text) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

// Runs a command and returns its stdout; nullopt when it fails.
std::optional<std::string> run(const std::string& command) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), &pclose);
  if (!pipe) return std::nullopt;
  std::string output;
  char buffer[65536];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe.get())) > 0) output.append(buffer, n);
  const int status = pclose(pipe.release());
  if (status != 0) return std::nullopt;
  return output;
}

class Hyparquet : public ::testing::TestWithParam<std::tuple<bool, Codec>> {
 protected:
  void SetUp() override {
    // JP_HYPARQUET_DIR overrides the folder scripts/setup installs into (<build>/npm).
    const char* dir = std::getenv("JP_HYPARQUET_DIR");
    if (dir == nullptr || *dir == '\0') dir = JP_HYPARQUET_DEFAULT_DIR;
    if (!std::filesystem::exists(std::filesystem::path(dir) / "node_modules" / "hyparquet")) {
      GTEST_SKIP() << "no node_modules/hyparquet under JP_HYPARQUET_DIR=" << dir;
    }
    if (!run("node --version >/dev/null 2>&1")) GTEST_SKIP() << "node not found";
    dir_ = dir;
  }
  std::string dir_;
};

TEST_P(Hyparquet, ReadsWhatWeWrite) {
  const auto [dictionary, codec] = GetParam();
  WriterOptions options;
  options.dictionary = dictionary;
  options.codec = codec;
  options.row_group_size = 40;   // several row groups
  options.data_page_size = 256;  // several pages per chunk
  ParquetWriter writer(options);
  std::vector<uint8_t> bools;
  std::vector<int32_t> int32s;
  std::vector<int64_t> int64s;
  std::vector<double> doubles;
  std::vector<std::string> strings;
  std::vector<std::vector<double>> lists;
  const int rows = 100;
  for (int row = 0; row < rows; ++row) {
    bools.push_back(row % 3 == 0);
    int32s.push_back(row * 1000 - 50000);
    int64s.push_back((int64_t{1} << 40) * (row % 7) - row);
    doubles.push_back(row == 5 ? 1e300 : row * 0.1 - 3);
    strings.push_back(row % 4 == 0 ? "Zürich, \"quoted\"" : "id_" + std::to_string(row % 9));
    std::vector<double> list;
    for (int i = 0; i < row % 6; ++i) list.push_back(row + i * 0.25);
    if (row == 50) list.assign(300, -1.5);  // long list
    lists.push_back(std::move(list));
  }
  writer.add_bool_column("flag", bools);
  writer.add_int32_column("i32", int32s);
  writer.add_int64_column("i64", int64s);
  writer.add_double_column("x", doubles);
  writer.add_string_column("name", strings);
  writer.add_double_list_column("points", lists);
  const auto path = jp::testing::make_temp_dir("jp-hyparquet") / "written.parquet";
  ASSERT_TRUE(writer.write(path).is_ok());

  const std::string script = std::string(JP_IO_TEST_DIR) + "/read_with_hyparquet.mjs";
  const std::optional<std::string> output = run(
      "node " + shell_quote(script) + " " + shell_quote(dir_) + " " + shell_quote(path.string()));
  ASSERT_TRUE(output.has_value()) << "hyparquet failed to read " << path;
  const nlohmann::json json = nlohmann::json::parse(*output);
  EXPECT_EQ(json["num_rows"].get<int>(), rows);
  EXPECT_EQ(json["created_by"].get<std::string>(), "jointpred");
  EXPECT_EQ(json["columns"], nlohmann::json({"flag", "i32", "i64", "x", "name", "points"}));
  ASSERT_EQ(json["rows"].size(), static_cast<size_t>(rows));
  for (int row = 0; row < rows; ++row) {
    const nlohmann::json& r = json["rows"][row];
    SCOPED_TRACE(row);
    EXPECT_EQ(r["flag"].get<bool>(), bools[row] != 0);
    EXPECT_EQ(r["i32"].get<int32_t>(), int32s[row]);
    EXPECT_EQ(r["i64"].get<std::string>(), std::to_string(int64s[row]));
    EXPECT_EQ(r["x"].get<double>(), doubles[row]);
    EXPECT_EQ(r["name"].get<std::string>(), strings[row]);
    EXPECT_EQ(r["points"].get<std::vector<double>>(), lists[row]);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Options, Hyparquet,
    ::testing::Combine(::testing::Bool(), ::testing::Values(Codec::kSnappy, Codec::kUncompressed)),
    [](const auto& info) {
      return std::string(std::get<0>(info.param) ? "Dictionary" : "Plain") +
             std::string(to_string(std::get<1>(info.param)));
    });

}  // namespace
}  // namespace jp::io
