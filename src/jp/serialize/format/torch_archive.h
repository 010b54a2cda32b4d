// torch.save zip archives: `<archive>/data.pkl` (pickle, pickle.h) plus one record
// `<archive>/data/<key>` per tensor storage and a `version` record, in the zip layer of
// zip_archive.h. Torch-free: tensors are views on storages (serialize/tensor_value.h makes
// torch::Tensors of them).
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "jp/core/status.h"
#include "jp/serialize/format/pickle.h"

namespace jp::serialize {

// Reads a torch.save file: the SIMPL reference checkpoints, plain {name: tensor} .pt files, and
// our own checkpoints. Storages are read as CPU data (map_location='cpu'). Any defect (missing
// file, not a zip, truncated, missing or mis-sized storage record, CRC mismatch, pickle content
// outside the allow-list) is an error naming the file; nothing in the file is executed.
Expected<pickle::ValuePtr> read_torch_archive(const std::filesystem::path& path);

// The same from bytes in memory; `name` is used in messages.
Expected<pickle::ValuePtr> read_torch_archive_bytes(std::span<const uint8_t> bytes,
                                                    const std::string& name);

// Serialises `root` as a torch.save-compatible archive (Python's torch.load reads it).
std::vector<uint8_t> torch_archive_bytes(const pickle::Value& root);

// Writes the archive atomically: to a temporary file next to `path`, then rename.
Status write_torch_archive(const std::filesystem::path& path, const pickle::Value& root);

}  // namespace jp::serialize
