// Logging facade (architecture.md §2.10): library code logs through this, never through std::cout.
// spdlog does the work; the CLI chooses the level once at start-up.
#pragma once

#include <spdlog/spdlog.h>

#include <string_view>

namespace jp::log {

enum class Level { kDebug, kInfo, kWarn, kError, kOff };

// Sets the global level; messages go to stderr.
void set_level(Level level);
// Parses "debug" | "info" | "warn" | "error" | "off"; false when unknown.
bool parse_level(std::string_view text, Level* level);

template <typename... Args>
void debug(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  spdlog::debug(fmt, std::forward<Args>(args)...);
}
template <typename... Args>
void info(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  spdlog::info(fmt, std::forward<Args>(args)...);
}
template <typename... Args>
void warn(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  spdlog::warn(fmt, std::forward<Args>(args)...);
}
template <typename... Args>
void error(spdlog::format_string_t<Args...> fmt, Args&&... args) {
  spdlog::error(fmt, std::forward<Args>(args)...);
}

}  // namespace jp::log
