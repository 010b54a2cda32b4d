#include "support/shared_dir.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <mutex>
#include <random>

#ifndef JP_SOURCE_DIR
#error "JP_SOURCE_DIR must be defined by the build"
#endif

namespace jp::testing {

std::optional<std::filesystem::path> shared_dir() {
  std::filesystem::path dir;
  if (const char* env = std::getenv("JP_SHARED_DIR"); env != nullptr && *env != '\0') {
    dir = env;
  } else {
    dir = std::filesystem::path(JP_SOURCE_DIR).parent_path() / "shared";
  }
  std::error_code ec;
  if (!std::filesystem::is_directory(dir / "data" / "av2", ec)) return std::nullopt;
  return dir;
}

std::filesystem::path source_dir() { return JP_SOURCE_DIR; }

std::vector<std::filesystem::path> shared_scenario_dirs() {
  std::vector<std::filesystem::path> dirs;
  const auto root = shared_dir();
  if (!root) return dirs;
  for (const auto& entry : std::filesystem::directory_iterator(*root / "data" / "av2")) {
    if (entry.is_directory()) dirs.push_back(entry.path());
  }
  std::sort(dirs.begin(), dirs.end());
  return dirs;
}

namespace {
std::vector<std::filesystem::path>& temp_dirs() {
  static std::vector<std::filesystem::path> dirs;
  return dirs;
}
void remove_temp_dirs() {
  for (const auto& dir : temp_dirs()) {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
}
}  // namespace

std::filesystem::path make_temp_dir(const std::string& prefix) {
  static std::once_flag once;
  // The list first, then the exit handler: handlers and static destructors run in reverse
  // order, so the list must outlive remove_temp_dirs (else it reads a destroyed vector).
  std::call_once(once, [] {
    temp_dirs();
    std::atexit(remove_temp_dirs);
  });
  std::random_device device;
  const auto dir = std::filesystem::temp_directory_path() /
                   (prefix + "-" + std::to_string(::getpid()) + "-" + std::to_string(device()));
  std::filesystem::create_directories(dir);
  temp_dirs().push_back(dir);
  return dir;
}

}  // namespace jp::testing
