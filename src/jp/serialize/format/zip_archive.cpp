#include "jp/serialize/format/zip_archive.h"

#include <zlib.h>

#include <algorithm>

#include "jp/core/check.h"

namespace jp::serialize {

namespace {

constexpr uint32_t kLocalHeader = 0x04034b50u;
constexpr uint32_t kCentralHeader = 0x02014b50u;
constexpr uint32_t kEndOfCentralDirectory = 0x06054b50u;
constexpr uint32_t kZip64Locator = 0x07064b50u;
constexpr uint32_t kZip64EndOfCentralDirectory = 0x06064b50u;
constexpr uint16_t kZip64Extra = 0x0001;

// Little-endian field of `n` bytes at `pos`; the caller has checked pos + n <= size.
uint64_t le(std::span<const uint8_t> b, uint64_t pos, int n) {
  uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | b[pos + static_cast<uint64_t>(i)];
  return v;
}

bool fits(std::span<const uint8_t> b, uint64_t pos, uint64_t n) {
  return pos <= b.size() && n <= b.size() - pos;
}

void put(std::vector<uint8_t>& out, uint64_t v, int n) {
  for (int i = 0; i < n; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}

}  // namespace

uint32_t crc32(std::span<const uint8_t> data) {
  // zlib's CRC-32 (the zip polynomial), in chunks that fit its uInt length.
  uLong c = ::crc32(0L, Z_NULL, 0);
  for (size_t pos = 0; pos < data.size();) {
    const size_t n = std::min<size_t>(data.size() - pos, 1u << 30);
    c = ::crc32(c, data.data() + pos, static_cast<uInt>(n));
    pos += n;
  }
  return static_cast<uint32_t>(c);
}

Expected<ZipReader> ZipReader::open(std::span<const uint8_t> b, const std::string& name) {
  const Error bad{name + ": not a zip archive or corrupt zip central directory"};
  if (b.size() < 22) return bad;
  // End of central directory record, searched backwards over a possible comment.
  uint64_t eocd = UINT64_MAX;
  const uint64_t lowest = b.size() >= 22 + 65535 ? b.size() - 22 - 65535 : 0;
  for (uint64_t pos = b.size() - 22 + 1; pos-- > lowest;) {
    if (le(b, pos, 4) == kEndOfCentralDirectory) {
      eocd = pos;
      break;
    }
  }
  if (eocd == UINT64_MAX) return bad;
  uint64_t entries = le(b, eocd + 10, 2);
  uint64_t cd_size = le(b, eocd + 12, 4);
  uint64_t cd_offset = le(b, eocd + 16, 4);
  if (entries == 0xFFFF || cd_size == 0xFFFFFFFFu || cd_offset == 0xFFFFFFFFu) {
    // Zip64: the locator just before the EOCD points at the zip64 EOCD record.
    if (eocd < 20 || le(b, eocd - 20, 4) != kZip64Locator) return bad;
    const uint64_t z64 = le(b, eocd - 20 + 8, 8);
    if (!fits(b, z64, 56) || le(b, z64, 4) != kZip64EndOfCentralDirectory) return bad;
    entries = le(b, z64 + 32, 8);
    cd_size = le(b, z64 + 40, 8);
    cd_offset = le(b, z64 + 48, 8);
  }
  if (!fits(b, cd_offset, cd_size)) return bad;
  ZipReader reader;
  reader.bytes_ = b;
  reader.name_ = name;
  uint64_t pos = cd_offset;
  const uint64_t end = cd_offset + cd_size;
  for (uint64_t idx = 0; idx < entries; ++idx) {
    if (pos > end || end - pos < 46 || le(b, pos, 4) != kCentralHeader) return bad;
    Entry entry;
    entry.method = static_cast<uint16_t>(le(b, pos + 10, 2));
    entry.crc = static_cast<uint32_t>(le(b, pos + 16, 4));
    uint64_t compressed = le(b, pos + 20, 4);
    uint64_t uncompressed = le(b, pos + 24, 4);
    const uint64_t name_len = le(b, pos + 28, 2);
    const uint64_t extra_len = le(b, pos + 30, 2);
    const uint64_t comment_len = le(b, pos + 32, 2);
    entry.local_offset = le(b, pos + 42, 4);
    if (end - pos - 46 < name_len + extra_len + comment_len) return bad;
    // Zip64 extended information: the 8-byte values of the fields that read 0xFFFFFFFF.
    for (uint64_t extra = pos + 46 + name_len; extra + 4 <= pos + 46 + name_len + extra_len;) {
      const uint64_t id = le(b, extra, 2);
      const uint64_t len = le(b, extra + 2, 2);
      if (extra + 4 + len > pos + 46 + name_len + extra_len) return bad;
      if (id == kZip64Extra) {
        uint64_t field = extra + 4;
        for (uint64_t* value : {&uncompressed, &compressed, &entry.local_offset}) {
          if (*value != 0xFFFFFFFFu) continue;
          if (field + 8 > extra + 4 + len) return bad;
          *value = le(b, field, 8);
          field += 8;
        }
      }
      extra += 4 + len;
    }
    entry.size = compressed;
    if (entry.method == 0 && compressed != uncompressed) return bad;
    std::string full(reinterpret_cast<const char*>(b.data() + pos + 46), name_len);
    if (idx == 0) reader.prefix_ = full.substr(0, full.find('/') + 1);
    reader.entries_.emplace(std::move(full), entry);
    pos += 46 + name_len + extra_len + comment_len;
  }
  if (reader.entries_.empty()) return Error{name + ": empty zip archive"};
  return reader;
}

bool ZipReader::has(const std::string& record) const {
  return entries_.count(prefix_ + record) > 0;
}

Expected<std::span<const uint8_t>> ZipReader::get(const std::string& record) const {
  const auto it = entries_.find(prefix_ + record);
  if (it == entries_.end()) return Error{name_ + ": record '" + record + "' not in the zip index"};
  const Entry& entry = it->second;
  if (entry.method != 0) {
    return Error{name_ + ": record '" + record + "' is compressed (method " +
                 std::to_string(entry.method) + "); torch.save archives store records"};
  }
  const Error corrupt{name_ + ": record '" + record + "' has a corrupt local header"};
  if (!fits(bytes_, entry.local_offset, 30) || le(bytes_, entry.local_offset, 4) != kLocalHeader) {
    return corrupt;
  }
  const uint64_t start = entry.local_offset + 30 + le(bytes_, entry.local_offset + 26, 2) +
                         le(bytes_, entry.local_offset + 28, 2);
  if (!fits(bytes_, start, entry.size)) {
    return Error{name_ + ": record '" + record + "' is truncated"};
  }
  const auto data = bytes_.subspan(start, entry.size);
  if (crc32(data) != entry.crc) {
    return Error{name_ + ": record '" + record + "' is corrupt (CRC-32 mismatch)"};
  }
  return data;
}

std::vector<uint8_t> write_zip(
    const std::string& folder,
    const std::vector<std::pair<std::string, std::span<const uint8_t>>>& records) {
  constexpr uint64_t kAlignment = 64;
  std::vector<uint8_t> out;
  std::vector<uint8_t> central;
  for (const auto& [record, data] : records) {
    const std::string name = folder + "/" + record;
    const uint64_t offset = out.size();
    JP_CHECK(offset < 0xFFFFFFFFu && data.size() < 0xFFFFFFFFu && name.size() < 0xFFFF,
             "zip: archives of 4 GiB and more are not supported");
    const uint32_t crc = crc32(data);
    // Pad with an extra field ("FB", as PyTorchStreamWriter) so that the data is aligned.
    const uint64_t header_end = offset + 30 + name.size() + 4;
    const uint64_t padding = (kAlignment - header_end % kAlignment) % kAlignment;
    put(out, kLocalHeader, 4);
    put(out, 20, 2);  // version needed
    put(out, 0, 2);   // flags
    put(out, 0, 2);   // stored
    put(out, 0, 2);   // time
    put(out, 0x21, 2);  // date 1980-01-01
    put(out, crc, 4);
    put(out, data.size(), 4);
    put(out, data.size(), 4);
    put(out, name.size(), 2);
    put(out, 4 + padding, 2);
    out.insert(out.end(), name.begin(), name.end());
    put(out, 0x4246, 2);  // "FB"
    put(out, padding, 2);
    out.insert(out.end(), padding, 0);
    out.insert(out.end(), data.begin(), data.end());

    put(central, kCentralHeader, 4);
    put(central, 20, 2);  // version made by
    put(central, 20, 2);  // version needed
    put(central, 0, 2);
    put(central, 0, 2);
    put(central, 0, 2);
    put(central, 0x21, 2);
    put(central, crc, 4);
    put(central, data.size(), 4);
    put(central, data.size(), 4);
    put(central, name.size(), 2);
    put(central, 0, 2);  // extra
    put(central, 0, 2);  // comment
    put(central, 0, 2);  // disk
    put(central, 0, 2);  // internal attributes
    put(central, 0, 4);  // external attributes
    put(central, offset, 4);
    central.insert(central.end(), name.begin(), name.end());
  }
  const uint64_t cd_offset = out.size();
  JP_CHECK(cd_offset + central.size() < 0xFFFFFFFFu && records.size() < 0xFFFF,
           "zip: archives of 4 GiB and more are not supported");
  out.insert(out.end(), central.begin(), central.end());
  put(out, kEndOfCentralDirectory, 4);
  put(out, 0, 2);
  put(out, 0, 2);
  put(out, records.size(), 2);
  put(out, records.size(), 2);
  put(out, central.size(), 4);
  put(out, cd_offset, 4);
  put(out, 0, 2);
  return out;
}

}  // namespace jp::serialize
