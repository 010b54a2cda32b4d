// The spellings of an enumeration in configuration files, flags and logs, written once per enum
// as a table ({value, "name"}, ...): parsing, printing and the "one of: a, b" of an error all read
// that table (ConfigRegistry::add_enum registers a configuration key of such a type).
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace jp {

template <typename E>
struct EnumName {
  E value;
  const char* name;
};

template <typename E>
using EnumNames = std::span<const EnumName<E>>;

// The value spelled `text` (exactly, no case folding); nullopt when none is.
template <typename E>
std::optional<E> parse_enum(EnumNames<E> names, std::string_view text) {
  for (const auto& n : names) {
    if (text == n.name) return n.value;
  }
  return std::nullopt;
}

// The spelling of `value`; "?" for a value outside the table (a cast integer).
template <typename E>
const char* enum_name(EnumNames<E> names, E value) {
  for (const auto& n : names) {
    if (n.value == value) return n.name;
  }
  return "?";
}

// "a, b, c" in table order (error messages, help texts).
template <typename E>
std::string enum_choices(EnumNames<E> names, const char* separator = ", ") {
  std::string out;
  for (const auto& n : names) {
    if (!out.empty()) out += separator;
    out += n.name;
  }
  return out;
}

}  // namespace jp
