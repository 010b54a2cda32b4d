// Making data-derived text (column names, paths from a file's schema) safe for one-line
// error messages: a corrupt or hostile file must not be able to break the "<file>: column
// '<name>': <cause>" line with control characters or flood it.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace jp::io {

// `text` with control bytes (and DEL) as \xNN, cut to about 200 bytes ("..." marks a cut).
std::string printable(std::string_view text);

// Path parts joined with '.', made printable.
std::string printable_path(const std::vector<std::string>& path);

}  // namespace jp::io
