// CSV rendering of decoded Parquet columns: what `jointpred parquet-cat` prints and what the
// golden tests compare against ../shared/golden/parquet/*.csv.
//
// Conventions: a header row of column names; doubles with 17 significant digits (%.17g,
// round-trips exactly), floats %.9g, booleans true/false, integers in decimal (unsigned for
// UINT_* columns), strings as they are, FIXED_LEN_BYTE_ARRAY / INT96 as lowercase hex; nulls
// empty; LIST cells as [v1;v2;...] ([] for an empty list, empty for a null one). A field is
// quoted with "" when it contains a comma, quote, CR or LF. Lines end with \n.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "jp/core/status.h"
#include "jp/io/column.h"
#include "jp/io/parquet_reader.h"

namespace jp::io {

// Appends `text` as one CSV field, quoted when needed.
void append_csv_field(std::string_view text, std::string* out);

// Appends the unquoted text of one slot (element) of `column`: empty when null.
void append_slot_text(const Column& column, int64_t slot, std::string* out);

// Appends the CSV field of one row of `column` (quoted when needed).
void append_csv_cell(const Column& column, int64_t row, std::string* out);

// Decodes the named columns (all when `columns` is empty; in the given order) and passes the
// CSV text to `sink` in pieces of some tens of kilobytes. Errors name the file and, for an
// unknown column, the column.
Status write_csv(const ParquetFile& file, const std::vector<std::string>& columns,
                 const std::function<void(std::string_view)>& sink);

}  // namespace jp::io
