// Locating ../shared (real AV2 files and golden numbers) for data tests.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace jp::testing {

// JP_SHARED_DIR if set, else <repo>/../shared; nullopt when it does not exist.
std::optional<std::filesystem::path> shared_dir();

// The scenario folders under shared/data/av2 (sorted), empty when absent.
std::vector<std::filesystem::path> shared_scenario_dirs();

// The repository root (configs/, tests/ data files).
std::filesystem::path source_dir();

// A fresh empty temporary directory, removed when the test process exits.
std::filesystem::path make_temp_dir(const std::string& prefix);

}  // namespace jp::testing

// Skips the current test when the shared folder is absent.
#define JP_REQUIRE_SHARED()                                                        \
  do {                                                                             \
    if (!::jp::testing::shared_dir()) {                                            \
      GTEST_SKIP() << "shared folder not found (set JP_SHARED_DIR); skipping real-data test"; \
    }                                                                              \
  } while (0)
