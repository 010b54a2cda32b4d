// The zip layer of torch.save archives, torch-free. Reading: the central directory (zip64
// included), each record's local header, stored (uncompressed) records only, as torch.save and
// LibTorch's PyTorchStreamWriter write them, every record checked against its CRC-32. Writing:
// stored records with their data 64-byte aligned (as PyTorchStreamWriter pads them), which
// Python's torch.load and LibTorch's PyTorchStreamReader read. Every offset and size read from
// the file is checked against the buffer before use.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "jp/core/status.h"

namespace jp::serialize {

class ZipReader {
 public:
  // Indexes `bytes`, which must outlive the reader; `name` is used in messages.
  static Expected<ZipReader> open(std::span<const uint8_t> bytes, const std::string& name);

  // Record names are relative to the archive's folder ("data.pkl" for "archive/data.pkl"): the
  // folder of the first entry, as PyTorchStreamReader takes it.
  bool has(const std::string& record) const;
  // The record's bytes (a view into the buffer); errors name the file and the record.
  Expected<std::span<const uint8_t>> get(const std::string& record) const;
  const std::string& name() const { return name_; }

 private:
  struct Entry {
    uint64_t local_offset = 0;
    uint64_t size = 0;
    uint32_t crc = 0;
    uint16_t method = 0;
  };
  std::span<const uint8_t> bytes_;
  std::string name_;
  std::string prefix_;
  std::map<std::string, Entry> entries_;  // by full name
};

// A zip of stored records, in order, under "<folder>/".
std::vector<uint8_t> write_zip(const std::string& folder,
                               const std::vector<std::pair<std::string, std::span<const uint8_t>>>&
                                   records);

// CRC-32 (the zip polynomial).
uint32_t crc32(std::span<const uint8_t> data);

}  // namespace jp::serialize
