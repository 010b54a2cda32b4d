#include "jp/train/checkpoint_archive.h"

#include <caffe2/serialize/in_memory_adapter.h>
#include <caffe2/serialize/inline_container.h>
#include <c10/core/ScalarType.h>
#include <c10/util/Exception.h>

#include <array>
#include <cstring>
#include <memory>
#include <unordered_map>
#include <utility>

#include "jp/core/file_util.h"

namespace jp::train {

namespace {

// ---- zip central directory: record CRCs ----
// LibTorch builds miniz with MINIZ_DISABLE_ZIP_READER_CRC32_CHECKS, so a flipped byte inside a
// tensor record would load silently. We read the CRC-32 of every record from the central
// directory and check each record we use against it.

uint32_t crc32(const uint8_t* data, size_t size) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t n = 0; n < 256; ++n) {
      uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < size; ++i) c = table[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

uint64_t le(const std::vector<uint8_t>& b, size_t pos, int n) {
  uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | b[pos + static_cast<size_t>(i)];
  return v;
}

// Full record name -> CRC-32, or an error for a malformed central directory.
Expected<std::unordered_map<std::string, uint32_t>> central_directory_crcs(
    const std::vector<uint8_t>& b, const std::string& name) {
  const Error bad{name + ": not a zip archive or corrupt zip central directory"};
  if (b.size() < 22) return bad;
  // End of central directory record, searched backwards over a possible comment.
  size_t eocd = std::string::npos;
  const size_t lowest = b.size() >= 22 + 65535 ? b.size() - 22 - 65535 : 0;
  for (size_t pos = b.size() - 22 + 1; pos-- > lowest;) {
    if (le(b, pos, 4) == 0x06054b50u) {
      eocd = pos;
      break;
    }
  }
  if (eocd == std::string::npos) return bad;
  uint64_t entries = le(b, eocd + 10, 2);
  uint64_t cd_size = le(b, eocd + 12, 4);
  uint64_t cd_offset = le(b, eocd + 16, 4);
  if (entries == 0xFFFF || cd_size == 0xFFFFFFFFu || cd_offset == 0xFFFFFFFFu) {
    // Zip64: locator just before the EOCD points at the zip64 EOCD record.
    if (eocd < 20 || le(b, eocd - 20, 4) != 0x07064b50u) return bad;
    const uint64_t z64 = le(b, eocd - 20 + 8, 8);
    if (z64 > b.size() || b.size() - z64 < 56 || le(b, z64, 4) != 0x06064b50u) return bad;
    entries = le(b, z64 + 32, 8);
    cd_size = le(b, z64 + 40, 8);
    cd_offset = le(b, z64 + 48, 8);
  }
  if (cd_offset > b.size() || cd_size > b.size() - cd_offset) return bad;
  std::unordered_map<std::string, uint32_t> crcs;
  size_t pos = cd_offset;
  const size_t end = cd_offset + cd_size;
  for (uint64_t idx = 0; idx < entries; ++idx) {
    if (pos > end || end - pos < 46 || le(b, pos, 4) != 0x02014b50u) return bad;
    const auto crc = static_cast<uint32_t>(le(b, pos + 16, 4));
    const size_t name_len = le(b, pos + 28, 2);
    const size_t extra_len = le(b, pos + 30, 2);
    const size_t comment_len = le(b, pos + 32, 2);
    if (end - pos - 46 < name_len + extra_len + comment_len) return bad;
    crcs[std::string(reinterpret_cast<const char*>(b.data() + pos + 46), name_len)] = crc;
    pos += 46 + name_len + extra_len + comment_len;
  }
  return crcs;
}

// Reads records through PyTorchStreamReader and checks them against the central directory.
class RecordSource {
 public:
  RecordSource(caffe2::serialize::PyTorchStreamReader& reader,
               std::unordered_map<std::string, uint32_t> crcs, std::string name)
      : reader_(reader), crcs_(std::move(crcs)), name_(std::move(name)) {
    // Every record lives under "<archive>/"; take the prefix from any entry.
    for (const auto& [full, crc] : crcs_) {
      prefix_ = full.substr(0, full.find('/') + 1);
      break;
    }
  }
  bool has(const std::string& record) { return reader_.hasRecord(record); }
  Expected<std::pair<at::DataPtr, size_t>> get(const std::string& record) {
    auto [data, size] = reader_.getRecord(record);
    auto it = crcs_.find(prefix_ + record);
    if (it == crcs_.end()) return Error{name_ + ": record '" + record + "' not in the zip index"};
    if (crc32(static_cast<const uint8_t*>(data.get()), size) != it->second) {
      return Error{name_ + ": record '" + record + "' is corrupt (CRC-32 mismatch)"};
    }
    return std::make_pair(std::move(data), size);
  }
  const std::string& name() const { return name_; }

 private:
  caffe2::serialize::PyTorchStreamReader& reader_;
  std::unordered_map<std::string, uint32_t> crcs_;
  std::string name_;
  std::string prefix_;
};


// Storage key -> flat tensor, from `data/<key>` records; the size must match exactly.
pickle::StorageLoader record_loader(RecordSource& source) {
  return [&source](const std::string& key, torch::ScalarType dtype,
                   int64_t numel) -> Expected<torch::Tensor> {
    const std::string record = "data/" + key;
    if (!source.has(record)) {
      return Error{source.name() + ": storage record '" + record + "' is missing"};
    }
    JP_ASSIGN_OR_RETURN(auto blob, source.get(record));
    const auto& [data, size] = blob;
    const uint64_t expected = static_cast<uint64_t>(numel) * c10::elementSize(dtype);
    if (size != expected) {
      return Error{source.name() + ": storage record '" + record + "' has " +
                   std::to_string(size) + " bytes, expected " + std::to_string(expected) + " (" +
                   std::to_string(numel) + " x " + c10::toString(dtype) + ")"};
    }
    auto tensor = torch::empty({numel}, torch::TensorOptions().dtype(dtype));
    if (size > 0) std::memcpy(tensor.data_ptr(), data.get(), size);
    return tensor;
  };
}

Expected<pickle::ValuePtr> read_with(RecordSource& source) {
  const std::string& name = source.name();
  if (source.has("byteorder")) {
    JP_ASSIGN_OR_RETURN(auto blob, source.get("byteorder"));
    const std::string order(static_cast<const char*>(blob.first.get()), blob.second);
    if (order != "little") return Error{name + ": unsupported byte order '" + order + "'"};
  }
  if (!source.has("data.pkl")) return Error{name + ": no data.pkl record (not torch.save)"};
  JP_ASSIGN_OR_RETURN(auto blob, source.get("data.pkl"));
  const std::span<const uint8_t> bytes(static_cast<const uint8_t*>(blob.first.get()), blob.second);
  return pickle::unpickle(bytes, record_loader(source), name + ": data.pkl");
}

}  // namespace

Expected<pickle::ValuePtr> read_torch_archive(const std::filesystem::path& path) {
  JP_ASSIGN_OR_RETURN(auto bytes, read_file_bytes(path));
  return read_torch_archive_bytes(bytes, path.string());
}

Expected<pickle::ValuePtr> read_torch_archive_bytes(const std::vector<uint8_t>& bytes,
                                                    const std::string& name) {
  JP_ASSIGN_OR_RETURN(auto crcs, central_directory_crcs(bytes, name));
  try {
    auto adapter =
        std::make_shared<caffe2::serialize::MemoryReadAdapter>(bytes.data(), bytes.size());
    caffe2::serialize::PyTorchStreamReader reader(adapter);
    RecordSource source(reader, std::move(crcs), name);
    return read_with(source);
  } catch (const c10::Error& error) {
    return Error{name + ": not a readable torch archive: " + error.what_without_backtrace()};
  } catch (const std::exception& error) {
    return Error{name + ": not a readable torch archive: " + error.what()};
  }
}

std::vector<uint8_t> torch_archive_bytes(const pickle::Value& root) {
  std::vector<pickle::StorageRecord> storages;
  const auto data_pkl = pickle::pickle(root, &storages);
  std::vector<uint8_t> out;
  {
    caffe2::serialize::PyTorchStreamWriter writer([&out](const void* data, size_t size) {
      const auto* p = static_cast<const uint8_t*>(data);
      out.insert(out.end(), p, p + size);
      return size;
    });
    writer.writeRecord("data.pkl", data_pkl.data(), data_pkl.size());
    for (const auto& storage : storages) {
      writer.writeRecord("data/" + storage.key, storage.data.data_ptr(), storage.data.nbytes());
    }
    writer.writeEndOfFile();
  }
  return out;
}

Status write_torch_archive(const std::filesystem::path& path, const pickle::Value& root) {
  std::vector<uint8_t> bytes;
  try {
    bytes = torch_archive_bytes(root);
  } catch (const c10::Error& error) {
    return Status::error(path.string() + ": cannot serialise: " + error.what_without_backtrace());
  }
  return write_file_atomic(path, bytes);
}

}  // namespace jp::train
