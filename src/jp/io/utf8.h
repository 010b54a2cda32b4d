// UTF-8 validation for BYTE_ARRAY columns annotated UTF8 / STRING.
#pragma once

#include <string_view>

namespace jp::io {

// True when `text` is well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, nothing
// above U+10FFFF).
bool is_valid_utf8(std::string_view text);

}  // namespace jp::io
