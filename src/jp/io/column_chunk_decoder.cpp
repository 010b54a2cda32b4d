#include "jp/io/column_chunk_decoder.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <string>

#include "jp/io/byte_util.h"
#include "jp/io/compression.h"
#include "jp/io/parquet_metadata.h"
#include "jp/io/plain_decoder.h"
#include "jp/io/rle_hybrid_decoder.h"
#include "jp/io/utf8.h"
#include "jp/io/value_iterators.h"

namespace jp::io {

namespace {

std::string encoding_name(Encoding encoding) {
  const std::string_view name = to_string(encoding);
  if (name != "UNKNOWN") return std::string(name);
  return "UNKNOWN(" + std::to_string(static_cast<int32_t>(encoding)) + ")";
}

Status unsupported_encoding(Encoding encoding, PhysicalType type) {
  return Status::error("unsupported encoding " + encoding_name(encoding) + " for " +
                       std::string(to_string(type)) + " values");
}

// Expands the `values` entries at the end of `data` (starting at index `base`) to one entry
// per slot, zero for null slots. Walking backwards lets it work in place: the source index
// never passes the destination.
template <typename T>
void spread(std::vector<T>* data, size_t base, int64_t values, const std::vector<uint8_t>& valid) {
  size_t src = base + static_cast<size_t>(values);
  data->resize(base + valid.size());
  T* out = data->data() + base;
  for (size_t i = valid.size(); i-- > 0;) {
    out[i] = valid[i] ? (*data)[--src] : T{};
  }
}

template <typename T>
void gather(const std::vector<T>& dictionary, const std::vector<uint32_t>& indices, size_t count,
            std::vector<T>* out) {
  const auto n = static_cast<std::ptrdiff_t>(count);
  out->insert(out->end(), GatherIterator<T>(dictionary.data(), indices.data(), 0),
              GatherIterator<T>(dictionary.data(), indices.data(), n));
}

}  // namespace

ColumnChunkDecoder::ColumnChunkDecoder(Column* column, DecodeLimits limits)
    : column_(column), limits_(limits) {
  if (Column::stores_bytes(column_->type()) && column_->byte_offsets_.empty()) {
    column_->byte_offsets_.push_back(0);
  }
}

Status ColumnChunkDecoder::check_byte_budget(size_t more) const {
  if (column_->byte_data_.size() + more > static_cast<uint64_t>(limits_.max_bytes)) {
    return Status::error("values of more than " + std::to_string(limits_.max_bytes) +
                         " bytes exceed what a file of this size can plausibly hold");
  }
  return Status::ok();
}

void ColumnChunkDecoder::reserve(int64_t slots) {
  const size_t n = static_cast<size_t>(std::max<int64_t>(slots, 0));
  switch (column_->type()) {
    case PhysicalType::kBoolean:
      column_->bool_values_.reserve(n);
      break;
    case PhysicalType::kInt32:
      column_->int32_values_.reserve(n);
      break;
    case PhysicalType::kInt64:
      column_->int64_values_.reserve(n);
      break;
    case PhysicalType::kFloat:
      column_->float_values_.reserve(n);
      break;
    case PhysicalType::kDouble:
      column_->double_values_.reserve(n);
      break;
    default:
      column_->byte_offsets_.reserve(n + 1);
  }
}

Status ColumnChunkDecoder::decode_chunk(const ColumnChunkMeta& meta, std::span<const uint8_t> chunk,
                                        int64_t chunk_offset, int64_t num_rows) {
  const ColumnDescriptor& descriptor = column_->descriptor_;
  if (meta.type != descriptor.type) {
    return Status::error("column chunk has type " + std::string(to_string(meta.type)) +
                         ", the schema says " + std::string(to_string(descriptor.type)));
  }
  if (!is_supported_codec(meta.codec)) {
    const std::string_view name = to_string(meta.codec);
    return Status::error(
        "unsupported codec " +
        (name != "UNKNOWN" ? std::string(name) : std::to_string(static_cast<int32_t>(meta.codec))));
  }
  codec_ = meta.codec;
  dictionary_ = Column();
  dictionary_.descriptor_ = descriptor;
  if (Column::stores_bytes(descriptor.type)) dictionary_.byte_offsets_.push_back(0);
  has_dictionary_ = false;
  chunk_rows_ = 0;
  chunk_entries_ = 0;

  size_t pos = 0;
  while (chunk_entries_ < meta.num_values) {
    const int64_t page_offset = chunk_offset + static_cast<int64_t>(pos);
    const auto page_error = [page_offset](const std::string& cause) {
      return Status::error("page at offset " + std::to_string(page_offset) + ": " + cause);
    };
    if (pos >= chunk.size()) {
      return Status::error("column chunk ends after " + std::to_string(chunk_entries_) + " of " +
                           std::to_string(meta.num_values) + " values");
    }
    size_t header_size = 0;
    Expected<PageHeader> header = parse_page_header(chunk.subspan(pos), &header_size);
    if (!header) return page_error(header.error());
    const size_t body_begin = pos + header_size;
    const auto body_size = static_cast<size_t>(header->compressed_page_size);
    if (body_size > chunk.size() - body_begin) {
      return page_error("page of " + std::to_string(body_size) +
                        " bytes runs past the end of the column chunk");
    }
    const std::span<const uint8_t> body = chunk.subspan(body_begin, body_size);
    Status status;
    int64_t entries = 0;
    switch (header->type) {
      case PageType::kDictionaryPage:
        status = decode_dictionary_page(*header, body);
        break;
      case PageType::kDataPage:
        status = decode_data_page(*header, body, &entries);
        break;
      case PageType::kDataPageV2:
        status = decode_data_page_v2(*header, body, &entries);
        break;
      case PageType::kIndexPage:
        break;  // holds no values; readers skip it
      default:
        status = Status::error("unsupported page type " +
                               std::to_string(static_cast<int32_t>(header->type)));
    }
    if (!status) return page_error(status.message());
    chunk_entries_ += entries;
    pos = body_begin + body_size;
  }
  if (chunk_entries_ != meta.num_values) {
    return Status::error("pages hold " + std::to_string(chunk_entries_) +
                         " values, the column chunk metadata says " +
                         std::to_string(meta.num_values));
  }
  if (chunk_rows_ != num_rows) {
    return Status::error("column chunk holds " + std::to_string(chunk_rows_) +
                         " rows, its row group " + std::to_string(num_rows));
  }
  return Status::ok();
}

void ColumnChunkDecoder::finish() {
  if (column_->descriptor_.is_list) column_->list_offsets_.push_back(column_->num_slots_);
}

Status ColumnChunkDecoder::decode_dictionary_page(const PageHeader& header,
                                                  std::span<const uint8_t> body) {
  if (!header.dictionary_page) return Status::error("DICTIONARY_PAGE without its header");
  if (has_dictionary_) return Status::error("a second dictionary page in one column chunk");
  if (chunk_entries_ > 0) return Status::error("dictionary page after data pages");
  const DictionaryPageHeader& page = *header.dictionary_page;
  if (page.encoding != Encoding::kPlain && page.encoding != Encoding::kPlainDictionary) {
    return Status::error("unsupported dictionary page encoding " + encoding_name(page.encoding));
  }
  Status status =
      decompress(codec_, body, static_cast<size_t>(header.uncompressed_page_size), &page_buffer_);
  if (!status) return status;
  const ColumnDescriptor& descriptor = column_->descriptor_;
  status = decode_plain(descriptor.type, descriptor.type_length, page_buffer_, page.num_values,
                        &dictionary_);
  if (!status) return Status::error("dictionary: " + status.message());
  dictionary_.num_slots_ = page.num_values;
  if (descriptor.is_utf8 && descriptor.type == PhysicalType::kByteArray) {
    const std::string_view all(dictionary_.byte_data_.data(), dictionary_.byte_data_.size());
    bool ok = is_valid_utf8(all);
    for (int64_t slot = 0; ok && slot < dictionary_.num_slots_; ++slot) {
      const int64_t begin = dictionary_.byte_offsets_[slot];
      if (begin < dictionary_.byte_offsets_[slot + 1] &&
          (static_cast<uint8_t>(dictionary_.byte_data_[begin]) & 0xc0) == 0x80) {
        ok = false;
      }
    }
    if (!ok) return Status::error("invalid UTF-8 in a dictionary string");
  }
  if (Column::stores_bytes(descriptor.type)) {
    // A copy with 16 readable bytes past every entry, for the chunked copies of the gather.
    padded_dictionary_.assign(dictionary_.byte_data_.begin(), dictionary_.byte_data_.end());
    padded_dictionary_.resize(padded_dictionary_.size() + 16, 0);
  }
  has_dictionary_ = true;
  return Status::ok();
}

Status ColumnChunkDecoder::decode_levels(std::span<const uint8_t> bytes, int max_level,
                                         int64_t count, std::vector<uint8_t>* levels,
                                         const char* what) {
  const int bit_width = static_cast<int>(std::bit_width(static_cast<uint32_t>(max_level)));
  levels->resize(static_cast<size_t>(count));
  RleHybridDecoder decoder(bytes, bit_width);
  if (!decoder.decode(levels->data(), levels->size())) {
    return Status::error(std::string(what) + " levels: " + decoder.error());
  }
  const uint8_t highest = levels->empty() ? 0 : *std::max_element(levels->begin(), levels->end());
  if (highest > max_level) {
    return Status::error(std::string(what) + " level " + std::to_string(highest) +
                         " exceeds the maximum " + std::to_string(max_level));
  }
  return Status::ok();
}

Status ColumnChunkDecoder::decode_data_page(const PageHeader& header, std::span<const uint8_t> body,
                                            int64_t* entries) {
  if (!header.data_page) return Status::error("DATA_PAGE without its header");
  const DataPageHeader& page = *header.data_page;
  const int64_t count = page.num_values;
  if (count > limits_.max_entries - entries_decoded_) {
    return Status::error("page of " + std::to_string(count) +
                         " values exceeds what a file of this size can plausibly hold");
  }
  entries_decoded_ += count;

  std::span<const uint8_t> data;
  if (codec_ == Codec::kUncompressed) {
    if (body.size() != static_cast<size_t>(header.uncompressed_page_size)) {
      return Status::error("uncompressed page of " + std::to_string(body.size()) +
                           " bytes, page header says " +
                           std::to_string(header.uncompressed_page_size));
    }
    data = body;
  } else {
    Status status =
        decompress(codec_, body, static_cast<size_t>(header.uncompressed_page_size), &page_buffer_);
    if (!status) return status;
    data = page_buffer_;
  }

  // v1 body: [u32 length + rep levels] [u32 length + def levels] values; a level section is
  // absent when its maximum level is 0.
  const ColumnDescriptor& descriptor = column_->descriptor_;
  size_t pos = 0;
  const auto read_levels = [&](int max_level, Encoding encoding, std::vector<uint8_t>* levels,
                               const char* what) -> Status {
    if (max_level == 0) return Status::ok();
    if (encoding != Encoding::kRle) {
      return Status::error(std::string(what) + " levels encoded " + encoding_name(encoding) +
                           " are not supported");
    }
    if (data.size() - pos < 4) {
      return Status::error(std::string("truncated ") + what + " level length");
    }
    const uint32_t length = load_le<uint32_t>(data.data() + pos);
    pos += 4;
    if (length > data.size() - pos) {
      return Status::error(std::string(what) + " levels of " + std::to_string(length) +
                           " bytes run past the end of the page");
    }
    Status status = decode_levels(data.subspan(pos, length), max_level, count, levels, what);
    pos += length;
    return status;
  };
  Status status = read_levels(descriptor.max_repetition_level, page.repetition_level_encoding,
                              &rep_levels_, "repetition");
  if (!status) return status;
  status = read_levels(descriptor.max_definition_level, page.definition_level_encoding,
                       &def_levels_, "definition");
  if (!status) return status;
  *entries = count;
  return assemble(count, page.encoding, data.subspan(pos));
}

Status ColumnChunkDecoder::decode_data_page_v2(const PageHeader& header,
                                               std::span<const uint8_t> body, int64_t* entries) {
  if (!header.data_page_v2) return Status::error("DATA_PAGE_V2 without its header");
  const DataPageHeaderV2& page = *header.data_page_v2;
  const int64_t count = page.num_values;
  if (count > limits_.max_entries - entries_decoded_) {
    return Status::error("page of " + std::to_string(count) +
                         " values exceeds what a file of this size can plausibly hold");
  }
  entries_decoded_ += count;
  const size_t rep_length = static_cast<size_t>(page.repetition_levels_byte_length);
  const size_t def_length = static_cast<size_t>(page.definition_levels_byte_length);
  const size_t levels_length = rep_length + def_length;
  if (levels_length > body.size() ||
      levels_length > static_cast<size_t>(header.uncompressed_page_size)) {
    return Status::error("level lengths " + std::to_string(rep_length) + " + " +
                         std::to_string(def_length) + " exceed the page size");
  }
  // v2: levels come first, never compressed and without length prefixes.
  const ColumnDescriptor& descriptor = column_->descriptor_;
  if (descriptor.max_repetition_level > 0) {
    Status status = decode_levels(body.subspan(0, rep_length), descriptor.max_repetition_level,
                                  count, &rep_levels_, "repetition");
    if (!status) return status;
  }
  if (descriptor.max_definition_level > 0) {
    Status status =
        decode_levels(body.subspan(rep_length, def_length), descriptor.max_definition_level, count,
                      &def_levels_, "definition");
    if (!status) return status;
  }
  const std::span<const uint8_t> stored = body.subspan(levels_length);
  const size_t values_size = static_cast<size_t>(header.uncompressed_page_size) - levels_length;
  std::span<const uint8_t> values;
  if (page.is_compressed && codec_ != Codec::kUncompressed) {
    Status status = decompress(codec_, stored, values_size, &page_buffer_);
    if (!status) return status;
    values = page_buffer_;
  } else {
    if (stored.size() != values_size) {
      return Status::error("uncompressed values of " + std::to_string(stored.size()) +
                           " bytes, page header says " + std::to_string(values_size));
    }
    values = stored;
  }
  const int64_t rows_before = chunk_rows_;
  Status status = assemble(count, page.encoding, values);
  if (!status) return status;
  if (chunk_rows_ - rows_before != page.num_rows) {
    return Status::error("DATA_PAGE_V2 header says " + std::to_string(page.num_rows) +
                         " rows, its levels hold " + std::to_string(chunk_rows_ - rows_before));
  }
  *entries = count;
  return Status::ok();
}

void ColumnChunkDecoder::append_validity(int64_t slots, bool all_valid) {
  std::vector<uint8_t>& validity = column_->validity_;
  if (!validity_materialized_) {
    if (all_valid) return;
    validity.assign(static_cast<size_t>(column_->num_slots_), 1);
    validity_materialized_ = true;
  }
  if (all_valid) {
    validity.insert(validity.end(), static_cast<size_t>(slots), 1);
  } else {
    validity.insert(validity.end(), slot_valid_.begin(), slot_valid_.end());
  }
}

Status ColumnChunkDecoder::assemble(int64_t count, Encoding encoding,
                                    std::span<const uint8_t> values) {
  const ColumnDescriptor& descriptor = column_->descriptor_;
  const int max_def = descriptor.max_definition_level;
  const int64_t base = column_->num_slots_;

  if (!descriptor.is_list) {
    int64_t non_null = count;
    if (max_def > 0) {
      non_null = std::count(def_levels_.begin(), def_levels_.begin() + count,
                            static_cast<uint8_t>(max_def));
    }
    Status status = decode_values(encoding, values, non_null);
    if (!status) return status;
    const bool all_valid = non_null == count;
    if (!all_valid) {
      slot_valid_.resize(static_cast<size_t>(count));
      for (int64_t i = 0; i < count; ++i) slot_valid_[i] = def_levels_[i] == max_def;
      spread_values(base, non_null);
    }
    append_validity(count, all_valid);
    column_->num_slots_ += count;
    chunk_rows_ += count;
    return Status::ok();
  }

  // LIST: a repetition level of 0 starts a row. At or above the repeated node's definition
  // level the entry is an element (null unless fully defined); one below is an empty list,
  // lower still a null list.
  const int list_def = descriptor.repeated_definition_level;
  std::vector<int64_t>& list_offsets = column_->list_offsets_;
  std::vector<uint8_t>& list_validity = column_->list_validity_;
  slot_valid_.clear();
  int64_t non_null = 0;
  for (int64_t i = 0; i < count; ++i) {
    const int def = def_levels_[i];
    if (rep_levels_[i] == 0) {
      list_offsets.push_back(base + static_cast<int64_t>(slot_valid_.size()));
      ++chunk_rows_;
      const bool list_present = def >= list_def - 1;
      if (list_validity_materialized_) {
        list_validity.push_back(list_present ? 1 : 0);
      } else if (!list_present) {
        list_validity.assign(list_offsets.size() - 1, 1);
        list_validity.push_back(0);
        list_validity_materialized_ = true;
      }
    } else if (chunk_rows_ == 0) {
      return Status::error("the column chunk starts inside a list (repetition level 1)");
    } else if (def < list_def) {
      return Status::error("repetition level 1 on an empty or null list");
    }
    if (def >= list_def) {
      const bool present = def == max_def;
      slot_valid_.push_back(present ? 1 : 0);
      non_null += present ? 1 : 0;
    }
  }
  Status status = decode_values(encoding, values, non_null);
  if (!status) return status;
  const auto slots = static_cast<int64_t>(slot_valid_.size());
  const bool all_valid = non_null == slots;
  if (!all_valid) spread_values(base, non_null);
  append_validity(slots, all_valid);
  column_->num_slots_ += slots;
  return Status::ok();
}

void ColumnChunkDecoder::spread_values(int64_t base, int64_t values) {
  const auto at = static_cast<size_t>(base);
  switch (column_->type()) {
    case PhysicalType::kBoolean:
      spread(&column_->bool_values_, at, values, slot_valid_);
      return;
    case PhysicalType::kInt32:
      spread(&column_->int32_values_, at, values, slot_valid_);
      return;
    case PhysicalType::kInt64:
      spread(&column_->int64_values_, at, values, slot_valid_);
      return;
    case PhysicalType::kFloat:
      spread(&column_->float_values_, at, values, slot_valid_);
      return;
    case PhysicalType::kDouble:
      spread(&column_->double_values_, at, values, slot_valid_);
      return;
    default: {
      // Offsets: slot i ends where the last non-null slot at or before it ends.
      std::vector<int64_t>& offsets = column_->byte_offsets_;
      offsets_scratch_.assign(offsets.begin() + static_cast<ptrdiff_t>(at) + 1, offsets.end());
      offsets.resize(at + 1);
      size_t next = 0;
      for (const uint8_t valid : slot_valid_) {
        offsets.push_back(valid ? offsets_scratch_[next++] : offsets.back());
      }
      return;
    }
  }
}

Status ColumnChunkDecoder::decode_values(Encoding encoding, std::span<const uint8_t> values,
                                         int64_t count) {
  if (count == 0) return Status::ok();
  const ColumnDescriptor& descriptor = column_->descriptor_;
  switch (encoding) {
    case Encoding::kPlain: {
      const int64_t first_slot = static_cast<int64_t>(column_->byte_offsets_.size()) - 1;
      Status status = decode_plain(descriptor.type, descriptor.type_length, values, count, column_);
      if (!status) return status;
      status = check_byte_budget(0);
      if (!status) return status;
      return validate_utf8(first_slot);
    }
    case Encoding::kPlainDictionary:
    case Encoding::kRleDictionary:
      return decode_dictionary_indices(values, count);
    case Encoding::kRle: {
      if (descriptor.type != PhysicalType::kBoolean) {
        return unsupported_encoding(encoding, descriptor.type);
      }
      // RLE booleans: a four-byte length, then runs of bit width 1.
      if (values.size() < 4) return Status::error("truncated RLE boolean length");
      const uint32_t length = load_le<uint32_t>(values.data());
      if (length > values.size() - 4) {
        return Status::error("RLE booleans of " + std::to_string(length) +
                             " bytes run past the end of the page");
      }
      RleHybridDecoder decoder(values.subspan(4, length), 1);
      std::vector<uint8_t>& out = column_->bool_values_;
      const size_t at = out.size();
      out.resize(at + static_cast<size_t>(count));
      if (!decoder.decode(out.data() + at, static_cast<size_t>(count))) {
        out.resize(at);
        return Status::error(std::string("RLE booleans: ") + decoder.error());
      }
      return Status::ok();
    }
    default:
      return unsupported_encoding(encoding, descriptor.type);
  }
}

Status ColumnChunkDecoder::validate_utf8(int64_t first_value_slot) {
  const ColumnDescriptor& descriptor = column_->descriptor_;
  if (!descriptor.is_utf8 || descriptor.type != PhysicalType::kByteArray) return Status::ok();
  // The new values are valid one by one exactly when their concatenation is valid UTF-8 and
  // none starts with a continuation byte, which checks them in one pass.
  const std::vector<int64_t>& offsets = column_->byte_offsets_;
  const std::vector<char>& data = column_->byte_data_;
  const int64_t begin = offsets[first_value_slot];
  bool ok = is_valid_utf8(
      std::string_view(data.data() + begin, static_cast<size_t>(offsets.back() - begin)));
  for (size_t slot = static_cast<size_t>(first_value_slot); ok && slot + 1 < offsets.size();
       ++slot) {
    if (offsets[slot] < offsets[slot + 1] &&
        (static_cast<uint8_t>(data[offsets[slot]]) & 0xc0) == 0x80) {
      ok = false;
    }
  }
  return ok ? Status::ok() : Status::error("invalid UTF-8 in a string value");
}

Status ColumnChunkDecoder::decode_dictionary_indices(std::span<const uint8_t> values,
                                                     int64_t count) {
  if (!has_dictionary_) return Status::error("dictionary-encoded page without a dictionary page");
  if (values.empty()) return Status::error("dictionary indices: missing bit width");
  const int bit_width = values[0];
  if (bit_width > 32) {
    return Status::error("dictionary index bit width " + std::to_string(bit_width) +
                         " out of range 0..32");
  }
  const auto n = static_cast<size_t>(count);
  indices_.resize(n);
  RleHybridDecoder decoder(values.subspan(1), bit_width);
  if (!decoder.decode(indices_.data(), n)) {
    return Status::error(std::string("dictionary indices: ") + decoder.error());
  }
  // The OR of all indices bounds their maximum and vectorises well (SSE2 has no unsigned
  // 32-bit max); only when it reaches the dictionary size is the exact maximum needed.
  uint32_t any_bits = 0;
  for (const uint32_t index : indices_) any_bits |= index;
  const uint32_t highest = static_cast<int64_t>(any_bits) < dictionary_.num_slots_
                               ? any_bits
                               : *std::max_element(indices_.begin(), indices_.end());
  if (static_cast<int64_t>(highest) >= dictionary_.num_slots_) {
    return Status::error("dictionary index " + std::to_string(highest) +
                         " out of range (the dictionary has " +
                         std::to_string(dictionary_.num_slots_) + " entries)");
  }
  switch (column_->type()) {
    case PhysicalType::kBoolean:
      gather(dictionary_.bool_values_, indices_, n, &column_->bool_values_);
      return Status::ok();
    case PhysicalType::kInt32:
      gather(dictionary_.int32_values_, indices_, n, &column_->int32_values_);
      return Status::ok();
    case PhysicalType::kInt64:
      gather(dictionary_.int64_values_, indices_, n, &column_->int64_values_);
      return Status::ok();
    case PhysicalType::kFloat:
      gather(dictionary_.float_values_, indices_, n, &column_->float_values_);
      return Status::ok();
    case PhysicalType::kDouble:
      gather(dictionary_.double_values_, indices_, n, &column_->double_values_);
      return Status::ok();
    default: {
      const std::vector<int64_t>& dict_offsets = dictionary_.byte_offsets_;
      size_t total = 0;
      for (const uint32_t index : indices_) {
        total += static_cast<size_t>(dict_offsets[index + 1] - dict_offsets[index]);
      }
      Status status = check_byte_budget(total);
      if (!status) return status;
      // Strings are short (ids, categories): copying them in fixed 16-byte pieces from a
      // padded dictionary into an output with 16 bytes of slack avoids a memcpy call per
      // value, which would otherwise dominate the decoding of a scenario.
      constexpr size_t kChunk = 16;
      std::vector<char>& data = column_->byte_data_;
      std::vector<int64_t>& offsets = column_->byte_offsets_;
      size_t at = data.size();
      data.resize(at + total + kChunk);
      const size_t first_offset = offsets.size();
      offsets.resize(first_offset + n);
      const char* dict_data = padded_dictionary_.data();
      char* out = data.data();
      int64_t* out_offsets = offsets.data() + first_offset;
      for (size_t i = 0; i < n; ++i) {
        const uint32_t index = indices_[i];
        const int64_t begin = dict_offsets[index];
        const auto length = static_cast<size_t>(dict_offsets[index + 1] - begin);
        for (size_t copied = 0; copied < length; copied += kChunk) {
          std::memcpy(out + at + copied, dict_data + begin + copied, kChunk);
        }
        at += length;
        out_offsets[i] = static_cast<int64_t>(at);
      }
      data.resize(at);
      return Status::ok();
    }
  }
}

}  // namespace jp::io
