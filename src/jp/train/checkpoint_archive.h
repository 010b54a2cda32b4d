// torch.save zip archives: `<archive>/data.pkl` (pickle, checkpoint_pickle.h) plus one record
// `<archive>/data/<key>` per tensor storage and a `version` record. Records are read and written
// with LibTorch's caffe2::serialize::PyTorchStreamReader/Writer (the zip layer torch.save uses).
#pragma once

#include <filesystem>

#include "jp/core/status.h"
#include "jp/train/checkpoint_pickle.h"

namespace jp::train {

// Reads a torch.save file: the SIMPL reference checkpoints, plain {name: tensor} .pt files, and
// our own checkpoints. Tensors land on the CPU (map_location='cpu'). Any defect (missing file,
// not a zip, truncated, missing or mis-sized storage record, unsupported pickle content) is an
// error naming the file.
Expected<pickle::ValuePtr> read_torch_archive(const std::filesystem::path& path);

// The same from bytes in memory; `name` is used in messages.
Expected<pickle::ValuePtr> read_torch_archive_bytes(const std::vector<uint8_t>& bytes,
                                                    const std::string& name);

// Serialises `root` as a torch.save-compatible archive (Python's torch.load reads it).
std::vector<uint8_t> torch_archive_bytes(const pickle::Value& root);

// Writes the archive atomically: to a temporary file next to `path`, then rename.
Status write_torch_archive(const std::filesystem::path& path, const pickle::Value& root);

}  // namespace jp::train
