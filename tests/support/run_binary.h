// Running the jointpred binary from tests as a user would: exit code, stdout and stderr.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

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

namespace jp::testing {

// A child process running `binary args...` with extra environment entries ("NAME=value", which
// replace inherited ones of that name), stdout and stderr going to files.
struct Spawned {
  int pid = -1;
  std::string out_path, err_path;
};
Spawned spawn_binary(const std::string& binary, const std::vector<std::string>& args,
                     const std::vector<std::string>& env, const std::string& out_path,
                     const std::string& err_path);
// Waits up to `seconds` for the child; its exit code (128 + signal when killed), or -1 when it
// was still running at the deadline (it is then killed).
int wait_for(const Spawned& child, double seconds);
std::string read_text_file(const std::string& path);
// A loopback TCP port that was free a moment ago (the kernel's choice); 0 when none.
int free_loopback_port();

}  // namespace jp::testing
