// Progress reporting for long work (architecture.md §2.10): a redrawn bar with rate and ETA on a
// terminal, plain periodic log lines otherwise.
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace jp {

class Progress {
 public:
  // total <= 0: unknown total (no ETA).
  Progress(std::string label, int64_t total);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Thread-safe. `suffix` is shown after the counts (e.g. "loss 1.234").
  void advance(int64_t count = 1, const std::string& suffix = {});
  void set_suffix(const std::string& suffix);
  // Prints the final state; called by the destructor if not called before.
  void finish();

 private:
  void draw(bool final_line);

  std::string label_;
  int64_t total_;
  int64_t done_ = 0;
  std::string suffix_;
  bool tty_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  std::mutex mutex_;
};

}  // namespace jp
