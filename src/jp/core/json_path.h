// Error reporting inside JSON documents (map archives, forecast files): a failure carries the
// JSON path below the value being parsed (e.g. "[4].x"), built only on the error path, and
// document text is quoted so that hostile input cannot break a one-line message.
#pragma once

#include <algorithm>
#include <optional>
#include <string>
#include <string_view>

namespace jp::json {

struct Failure {
  std::string path;   // below the value being parsed
  std::string cause;
};
using Result = std::optional<Failure>;  // nullopt on success

inline Failure fail(std::string cause) { return Failure{std::string(), std::move(cause)}; }

// Prefixes the path of a failure with `segment` (".key" or "[i]").
inline Result under(Result result, std::string_view segment) {
  if (result) result->path.insert(0, segment);
  return result;
}

// "[index]". Appended piecewise: `"[" + std::string` trips GCC 12's false -Wrestrict.
inline std::string index_segment(size_t index) {
  std::string out = "[";
  out += std::to_string(index);
  out += ']';
  return out;
}

// Document text for a message: control characters, quotes and backslashes escaped, long text
// shortened (never inside a UTF-8 sequence), in single quotes.
inline std::string quoted(std::string_view text) {
  constexpr size_t kMaxShown = 48;
  std::string out = "'";
  size_t end = std::min(text.size(), kMaxShown);
  while (end < text.size() && end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80) {
    --end;
  }
  for (size_t i = 0; i < end; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7F || c == '\'' || c == '\\') {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xF];
    } else {
      out += static_cast<char>(c);
    }
  }
  if (end < text.size()) out += "...";
  out += "'";
  return out;
}

}  // namespace jp::json
