// Running the jointpred binary from tests as a user would: exit code, stdout and stderr.
#pragma once

#include <cstdint>
#include <string>

namespace jp::testing {

struct RunResult {
  int exit_code = -1;  // -1: did not exit normally
  std::string out;     // stdout
  std::string err;     // stderr
};

// Runs `binary args` through the shell (args are shell words), capturing both streams.
RunResult run_binary(const std::string& binary, const std::string& args);

// Number of '\n' in `text` (one-line errors are checked with it).
int64_t count_lines(const std::string& text);

}  // namespace jp::testing
