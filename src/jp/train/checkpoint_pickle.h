// A strict reader and writer for the pickle subset that torch.save emits (protocol 2), the data
// model of SIMPL reference checkpoints and of our own checkpoint files.
//
// Why not torch::pickle_load / torch::jit::Unpickler: on a checkpoint written by the reference's
// save_ckpt it fails on the OrderedDict state dict ("Expected GenericDict but got None") and on
// the optimizer state ("Unknown opcode"), simpl-spec.md §7; its Python-object support is
// TorchScript's, not torch.save's. This reader knows exactly the opcodes and globals below, checks
// every length against the buffer, and names the offending opcode/global and byte offset.
//
// Supported opcodes: PROTO (2), STOP, MARK, POP, POP_MARK, DUP, NONE, NEWTRUE, NEWFALSE, BININT,
// BININT1, BININT2, LONG1, BINFLOAT, BINUNICODE, EMPTY_TUPLE, TUPLE, TUPLE1-3, EMPTY_LIST, APPEND,
// APPENDS, EMPTY_DICT, SETITEM, SETITEMS, GLOBAL, REDUCE, BUILD, BINPERSID, BINPUT, LONG_BINPUT,
// BINGET, LONG_BINGET. Supported globals: collections.OrderedDict, torch._utils._rebuild_tensor_v2,
// torch._utils._rebuild_parameter, torch.<Type>Storage, torch.UntypedStorage, torch dtypes
// (torch.float32, ...), and the data-free type tags of LibTorch's torch::pickle_save
// (torch.jit._pickle.restore_type_tag, build_intlist/doublelist/boollist/tensorlist).
// Persistent ids: ('storage', <storage type>, key, location, numel).
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "jp/core/status.h"

namespace jp::train::pickle {

struct Value;
using ValuePtr = std::shared_ptr<Value>;

struct Value {
  enum class Kind {
    kNone, kBool, kInt, kFloat, kString, kTuple, kList, kDict, kTensor, kStorage, kGlobal,
  };
  Kind kind = Kind::kNone;
  bool bool_value = false;
  int64_t int_value = 0;
  double float_value = 0.0;
  std::string string_value;                             // kString; "module.name" for kGlobal
  std::vector<ValuePtr> items;                          // kTuple, kList
  std::vector<std::pair<ValuePtr, ValuePtr>> entries;   // kDict, insertion order
  bool ordered = false;                                 // kDict from collections.OrderedDict
  torch::Tensor tensor;                                 // kTensor; kStorage: flat [numel]
  // kTensor, kStorage: the storage location torch.save recorded ("cpu", "cuda:0", ...). The
  // data is always read onto the CPU (as torch.load with map_location="cpu"); the writer
  // records this string.
  std::string location = "cpu";

  static ValuePtr none();
  static ValuePtr boolean(bool value);
  static ValuePtr integer(int64_t value);
  static ValuePtr real(double value);
  static ValuePtr string(std::string value);
  static ValuePtr tuple(std::vector<ValuePtr> items);
  static ValuePtr list(std::vector<ValuePtr> items);
  static ValuePtr dict(bool ordered = false);
  static ValuePtr from_tensor(torch::Tensor tensor);

  bool is(Kind k) const { return kind == k; }
  // Dict entry with a string key, or nullptr.
  const Value* find(std::string_view key) const;
  // Appends a dict entry with a string key.
  void set(std::string key, ValuePtr value);
  // "dict", "int", ... for messages.
  const char* kind_name() const;
};

// Loads the bytes of storage `key` (numel elements of dtype) as a flat CPU tensor.
using StorageLoader =
    std::function<Expected<torch::Tensor>(const std::string& key, torch::ScalarType dtype,
                                          int64_t numel)>;

// Parses a pickle; errors are "<context>: <cause> at byte <offset>".
Expected<ValuePtr> unpickle(std::span<const uint8_t> bytes, const StorageLoader& load_storage,
                            const std::string& context);

// A tensor's storage, as the writer emits it.
struct StorageRecord {
  std::string key;      // record name under data/
  torch::Tensor data;   // contiguous CPU tensor
};

// Serialises `root` in torch.save's protocol-2 layout: tensors become _rebuild_tensor_v2 calls on
// persistent storages, appended to `storages` (keys "0", "1", ...). Readable by Python's torch.load
// (with the archive of checkpoint_archive.h) and by unpickle().
std::vector<uint8_t> pickle(const Value& root, std::vector<StorageRecord>* storages);

}  // namespace jp::train::pickle
