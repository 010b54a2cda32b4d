// Shortest round-trip text of a double, for error messages and the forecast file.
#pragma once

#include <charconv>
#include <string>

namespace jp::eval {

inline std::string number_text(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

}  // namespace jp::eval
