// Whole-file reads and atomic writes, with errors that name the file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "jp/core/status.h"

namespace jp {

// Reads a whole file. Refuses files larger than max_bytes (no absurd allocations).
Expected<std::vector<uint8_t>> read_file_bytes(const std::filesystem::path& path,
                                               uint64_t max_bytes = uint64_t{1} << 32);
Expected<std::string> read_file_text(const std::filesystem::path& path,
                                     uint64_t max_bytes = uint64_t{1} << 32);

// Writes to "<path>.tmp.<pid>" then renames over path, so readers never see a partial file.
Status write_file_atomic(const std::filesystem::path& path, std::span<const uint8_t> bytes);
Status write_file_atomic(const std::filesystem::path& path, std::string_view text);

}  // namespace jp
