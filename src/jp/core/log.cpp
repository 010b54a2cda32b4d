#include "jp/core/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace jp::log {

namespace {
std::shared_ptr<spdlog::logger> make_stderr_logger() {
  auto logger = spdlog::stderr_color_mt("jointpred");
  logger->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  return logger;
}
}  // namespace

void set_level(Level level) {
  static const bool installed = [] {
    spdlog::set_default_logger(make_stderr_logger());
    return true;
  }();
  (void)installed;
  switch (level) {
    case Level::kDebug: spdlog::set_level(spdlog::level::debug); break;
    case Level::kInfo: spdlog::set_level(spdlog::level::info); break;
    case Level::kWarn: spdlog::set_level(spdlog::level::warn); break;
    case Level::kError: spdlog::set_level(spdlog::level::err); break;
    case Level::kOff: spdlog::set_level(spdlog::level::off); break;
  }
}

bool parse_level(std::string_view text, Level* level) {
  if (text == "debug") *level = Level::kDebug;
  else if (text == "info") *level = Level::kInfo;
  else if (text == "warn") *level = Level::kWarn;
  else if (text == "error") *level = Level::kError;
  else if (text == "off") *level = Level::kOff;
  else return false;
  return true;
}

}  // namespace jp::log
