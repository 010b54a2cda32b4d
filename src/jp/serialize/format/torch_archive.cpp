#include "jp/serialize/format/torch_archive.h"

#include <new>
#include <utility>

#include "jp/core/check.h"
#include "jp/core/file_util.h"
#include "jp/serialize/format/zip_archive.h"

namespace jp::serialize {

namespace {

// The file format version torch.save writes next to data.pkl (LibTorch 1.13 and later read it).
constexpr char kVersionRecord[] = "3\n";

}  // namespace

Expected<pickle::ValuePtr> read_torch_archive(const std::filesystem::path& path) {
  JP_ASSIGN_OR_RETURN(auto bytes, read_file_bytes(path));
  return read_torch_archive_bytes(bytes, path.string());
}

Expected<pickle::ValuePtr> read_torch_archive_bytes(std::span<const uint8_t> bytes,
                                                    const std::string& name) {
  try {
    JP_ASSIGN_OR_RETURN(const ZipReader zip, ZipReader::open(bytes, name));
    if (zip.has("byteorder")) {
      JP_ASSIGN_OR_RETURN(const auto record, zip.get("byteorder"));
      const std::string order(record.begin(), record.end());
      if (order != "little") return Error{name + ": unsupported byte order '" + order + "'"};
    }
    if (!zip.has("data.pkl")) return Error{name + ": no data.pkl record (not torch.save)"};
    JP_ASSIGN_OR_RETURN(const auto data_pkl, zip.get("data.pkl"));
    const pickle::StorageLoader load = [&zip](const std::string& key, pickle::Dtype,
                                              int64_t) -> Expected<std::span<const uint8_t>> {
      const std::string record = "data/" + key;
      if (!zip.has(record)) {
        return Error{zip.name() + ": storage record '" + record + "' is missing"};
      }
      return zip.get(record);
    };
    return pickle::unpickle(data_pkl, load, name + ": data.pkl");
  } catch (const std::bad_alloc&) {
    return Error{name + ": out of memory while reading the archive"};
  }
}

std::vector<uint8_t> torch_archive_bytes(const pickle::Value& root) {
  std::vector<pickle::StorageRecord> storages;
  const auto data_pkl = pickle::pickle(root, &storages);
  std::vector<std::pair<std::string, std::span<const uint8_t>>> records;
  records.emplace_back("data.pkl", data_pkl);
  for (const auto& storage : storages) {
    records.emplace_back("data/" + storage.key, storage.storage->bytes);
  }
  records.emplace_back(
      "version", std::span(reinterpret_cast<const uint8_t*>(kVersionRecord), sizeof(kVersionRecord) - 1));
  return write_zip("archive", records);
}

Status write_torch_archive(const std::filesystem::path& path, const pickle::Value& root) {
  std::vector<uint8_t> bytes;
  try {
    bytes = torch_archive_bytes(root);
  } catch (const ContractError& error) {
    return Status::error(path.string() + ": cannot serialise: " + error.what());
  }
  return write_file_atomic(path, bytes);
}

}  // namespace jp::serialize
