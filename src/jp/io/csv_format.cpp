#include "jp/io/csv_format.h"

#include <charconv>
#include <cstring>

#include "jp/io/message_text.h"

namespace jp::io {

namespace {

constexpr size_t kFlushSize = size_t{64} << 10;

// ConvertedType UINT_8 .. UINT_64.
bool is_unsigned(const ColumnDescriptor& descriptor) {
  return descriptor.converted_type && *descriptor.converted_type >= 11 &&
         *descriptor.converted_type <= 14;
}

template <typename T, typename... Args>
void append_number(T value, std::string* out, Args... args) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value, args...);
  out->append(buffer, result.ptr);
}

void append_hex(std::string_view bytes, std::string* out) {
  static constexpr char kDigits[] = "0123456789abcdef";
  for (const char c : bytes) {
    const auto byte = static_cast<uint8_t>(c);
    out->push_back(kDigits[byte >> 4]);
    out->push_back(kDigits[byte & 0xf]);
  }
}

bool needs_quotes(std::string_view text) {
  return text.find_first_of(",\"\r\n") != std::string_view::npos;
}

}  // namespace

void append_csv_field(std::string_view text, std::string* out) {
  if (!needs_quotes(text)) {
    out->append(text);
    return;
  }
  out->push_back('"');
  for (const char c : text) {
    if (c == '"') out->push_back('"');
    out->push_back(c);
  }
  out->push_back('"');
}

void append_slot_text(const Column& column, int64_t slot, std::string* out) {
  if (!column.valid(slot)) return;
  const auto index = static_cast<size_t>(slot);
  switch (column.type()) {
    case PhysicalType::kBoolean:
      out->append(column.bool_values_[index] ? "true" : "false");
      return;
    case PhysicalType::kInt32:
      if (is_unsigned(column.descriptor_)) {
        append_number(static_cast<uint32_t>(column.int32_values_[index]), out);
      } else {
        append_number(column.int32_values_[index], out);
      }
      return;
    case PhysicalType::kInt64:
      if (is_unsigned(column.descriptor_)) {
        append_number(static_cast<uint64_t>(column.int64_values_[index]), out);
      } else {
        append_number(column.int64_values_[index], out);
      }
      return;
    case PhysicalType::kFloat:
      // to_chars with a precision formats exactly like printf's %.9g.
      append_number(column.float_values_[index], out, std::chars_format::general, 9);
      return;
    case PhysicalType::kDouble:
      append_number(column.double_values_[index], out, std::chars_format::general, 17);
      return;
    case PhysicalType::kByteArray:
      out->append(column.bytes(slot));
      return;
    case PhysicalType::kFixedLenByteArray:
    case PhysicalType::kInt96:
      append_hex(column.bytes(slot), out);
      return;
  }
}

void append_csv_cell(const Column& column, int64_t row, std::string* out) {
  const bool may_need_quotes =
      column.descriptor_.is_list || column.type() == PhysicalType::kByteArray;
  if (!column.descriptor_.is_list) {
    if (!may_need_quotes) {
      append_slot_text(column, row, out);
      return;
    }
    if (!column.valid(row)) return;
    append_csv_field(column.bytes(row), out);
    return;
  }
  if (!column.list_valid(row)) return;
  std::string text = "[";
  const auto offsets = column.list_offsets();
  for (int64_t slot = offsets[row]; slot < offsets[row + 1]; ++slot) {
    if (slot > offsets[row]) text.push_back(';');
    append_slot_text(column, slot, &text);
  }
  text.push_back(']');
  append_csv_field(text, out);
}

Status write_csv(const ParquetFile& file, const std::vector<std::string>& columns,
                 const std::function<void(std::string_view)>& sink) {
  std::vector<Column> decoded;
  if (columns.empty()) {
    for (size_t index = 0; index < file.columns().size(); ++index) {
      Expected<Column> column = file.read_column(static_cast<int>(index));
      if (!column) return column.status();
      decoded.push_back(std::move(column).value());
    }
  } else {
    for (const std::string& name : columns) {
      Expected<Column> column = file.read_column(name);
      if (!column) return column.status();
      decoded.push_back(std::move(column).value());
    }
  }
  for (const Column& column : decoded) {
    if (column.num_rows() != file.num_rows()) {
      return Status::error(file.name() + ": column '" + printable(column.name()) + "' has " +
                           std::to_string(column.num_rows()) + " rows, the file " +
                           std::to_string(file.num_rows()));
    }
  }
  std::string text;
  text.reserve(kFlushSize + 4096);
  for (size_t c = 0; c < decoded.size(); ++c) {
    if (c > 0) text.push_back(',');
    append_csv_field(decoded[c].name(), &text);
  }
  text.push_back('\n');
  for (int64_t row = 0; row < file.num_rows(); ++row) {
    for (size_t c = 0; c < decoded.size(); ++c) {
      if (c > 0) text.push_back(',');
      append_csv_cell(decoded[c], row, &text);
    }
    text.push_back('\n');
    if (text.size() >= kFlushSize) {
      sink(text);
      text.clear();
    }
  }
  if (!text.empty()) sink(text);
  return Status::ok();
}

}  // namespace jp::io
