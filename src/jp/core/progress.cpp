#include "jp/core/progress.h"

#include <unistd.h>

#include <cstdio>

#include "jp/core/log.h"

namespace jp {

namespace {
std::string format_duration(double seconds) {
  if (seconds < 0 || seconds > 1e7) return "--:--";
  const auto total = static_cast<int64_t>(seconds + 0.5);
  char buffer[32];
  if (total >= 3600) {
    std::snprintf(buffer, sizeof(buffer), "%ld:%02ld:%02ld", static_cast<long>(total / 3600),
                  static_cast<long>((total / 60) % 60), static_cast<long>(total % 60));
  } else {
    std::snprintf(buffer, sizeof(buffer), "%02ld:%02ld", static_cast<long>(total / 60),
                  static_cast<long>(total % 60));
  }
  return buffer;
}
}  // namespace

Progress::Progress(std::string label, int64_t total)
    : label_(std::move(label)),
      total_(total),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { finish(); }

void Progress::advance(int64_t count, const std::string& suffix) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ += count;
  if (!suffix.empty()) suffix_ = suffix;
  const auto now = std::chrono::steady_clock::now();
  const auto interval = tty_ ? std::chrono::milliseconds(100) : std::chrono::milliseconds(10000);
  if (now - last_draw_ >= interval) {
    last_draw_ = now;
    draw(false);
  }
}

void Progress::set_suffix(const std::string& suffix) {
  std::lock_guard<std::mutex> lock(mutex_);
  suffix_ = suffix;
}

void Progress::finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  draw(true);
}

void Progress::draw(bool final_line) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? static_cast<double>(done_) / elapsed : 0.0;
  const double eta = (total_ > 0 && rate > 0) ? static_cast<double>(total_ - done_) / rate : -1;
  char counts[96];
  if (total_ > 0) {
    std::snprintf(counts, sizeof(counts), "%ld/%ld", static_cast<long>(done_),
                  static_cast<long>(total_));
  } else {
    std::snprintf(counts, sizeof(counts), "%ld", static_cast<long>(done_));
  }
  char timing[96];
  std::snprintf(timing, sizeof(timing), "%.1f/s %s<%s", rate, format_duration(elapsed).c_str(),
                format_duration(eta).c_str());
  if (tty_) {
    std::string bar;
    if (total_ > 0) {
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(kWidth * std::min<double>(1.0, 1.0 * done_ / total_));
      // Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive) on the operator+
      // chain.
      bar += '[';
      bar.append(static_cast<size_t>(filled), '#');
      bar.append(static_cast<size_t>(kWidth - filled), ' ');
      bar += "] ";
    }
    std::fprintf(stderr, "\r\033[2K%s %s%s %s %s", label_.c_str(), bar.c_str(), counts, timing,
                 suffix_.c_str());
    if (final_line) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  } else {
    log::info("{} {} {} {}", label_, counts, timing, suffix_);
  }
}

}  // namespace jp
