#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "jp/core/file_util.h"
#include "jp/core/status.h"
#include "support/shared_dir.h"

namespace jp {
namespace {

Expected<int> parse_positive(int value) {
  if (value <= 0) return Error{"value " + std::to_string(value) + " is not positive"};
  return value;
}

Expected<int> doubled(int value) {
  JP_ASSIGN_OR_RETURN(int checked, parse_positive(value));
  return checked * 2;
}

Status check_twice(int value) {
  JP_RETURN_IF_ERROR(parse_positive(value));
  JP_RETURN_IF_ERROR(parse_positive(value - 1));
  return Status::ok();
}

TEST(Status, ExpectedPropagation) {
  EXPECT_EQ(*doubled(4), 8);
  const auto failed = doubled(-3);
  ASSERT_FALSE(failed);
  EXPECT_EQ(failed.error(), "value -3 is not positive");
  EXPECT_THROW((void)failed.value(), ContractError);
  EXPECT_TRUE(check_twice(5));
  const Status status = check_twice(1);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.message(), "value 0 is not positive");
  EXPECT_EQ(Status::error("cause").with_context("file.x").message(), "file.x: cause");
  EXPECT_EQ(doubled(0).with_context("ctx").error(), "ctx: value 0 is not positive");
}

TEST(Check, ThrowsContractErrorWithMessage) {
  try {
    JP_CHECK(1 + 1 == 3, "arithmetic ", 42);
    FAIL() << "no throw";
  } catch (const ContractError& e) {
    EXPECT_NE(std::string(e.what()).find("1 + 1 == 3"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("arithmetic 42"), std::string::npos);
  }
}

TEST(FileUtil, ReadWriteAtomic) {
  const auto dir = testing::make_temp_dir("jp-core");
  const auto path = dir / "a.bin";
  ASSERT_TRUE(write_file_atomic(path, std::string_view("hello")));
  auto text = read_file_text(path);
  ASSERT_TRUE(text) << text.error();
  EXPECT_EQ(*text, "hello");
  // No temporary file is left behind.
  int files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
  auto limited = read_file_bytes(path, 3);
  ASSERT_FALSE(limited);
  EXPECT_NE(limited.error().find("exceeds the limit"), std::string::npos);
  auto missing = read_file_bytes(dir / "missing");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("missing: no such file"), std::string::npos);
  auto directory = read_file_bytes(dir);
  ASSERT_FALSE(directory);
  EXPECT_NE(directory.error().find("is a directory"), std::string::npos);
  const Status bad = write_file_atomic(dir / "no" / "such" / "dir" / "x", std::string_view("x"));
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.message().find("cannot create"), std::string::npos);
}

}  // namespace
}  // namespace jp
