// The SHA-256 of a checkpoint file, recorded with a run that starts from it (train --init) and
// with an export, so that a result names the exact weights it came from.
#pragma once

#include <filesystem>
#include <string>

#include "jp/core/status.h"

namespace jp::serialize {

// Lower-case hex SHA-256 of a file's bytes (OpenSSL).
Expected<std::string> sha256_file_hex(const std::filesystem::path& path);

}  // namespace jp::serialize
