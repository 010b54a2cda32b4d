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
//
// Loading runs no code: GLOBAL resolves only the names above (anything else, e.g. os.system or
// builtins.eval, is refused when the GLOBAL opcode is read), REDUCE calls none of them but
// builds the value each stands for, and every other opcode (INST, OBJ, NEWOBJ, EXT*, STACK_GLOBAL,
// PERSID, protocol 3+ frames) is an error. Containers are not modified once another holds them,
// so the value tree has no cycles, and its depth is bounded.
//
// This layer is torch-free (the fuzzer links it without LibTorch): a tensor is a view on a
// Storage, the record's bytes; serialize/tensor_value.h turns it into a torch::Tensor.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "jp/core/status.h"

namespace jp::serialize::pickle {

// The element types torch.save stores (torch.<Type>Storage / torch.<dtype>).
enum class Dtype : uint8_t {
  kFloat32, kFloat64, kFloat16, kBFloat16, kInt64, kInt32, kInt16, kInt8, kUInt8, kBool,
};
size_t element_size(Dtype dtype);
const char* dtype_name(Dtype dtype);  // "float32", ...

// One storage record: `numel` elements of `dtype`, little-endian, as torch.save writes them.
struct Storage {
  Dtype dtype = Dtype::kFloat32;
  int64_t numel = 0;
  // The storage location torch.save recorded ("cpu", "cuda:0", ...). The data is always read
  // onto the CPU (as torch.load with map_location="cpu"); the writer records this string.
  std::string location = "cpu";
  std::vector<uint8_t> bytes;  // numel * element_size(dtype)
};
using StoragePtr = std::shared_ptr<const Storage>;

// A tensor as _rebuild_tensor_v2 describes it: a strided view on a storage, checked to lie
// inside it.
struct TensorView {
  StoragePtr storage;
  int64_t offset = 0;            // in elements
  std::vector<int64_t> sizes;
  std::vector<int64_t> strides;  // in elements
};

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
  TensorView tensor;                                    // kTensor; kStorage: .storage only
  // Reader bookkeeping: nesting depth (1 for a leaf), and whether a container holds the value
  // (held values are never modified, which keeps the tree acyclic).
  uint32_t depth = 1;
  bool held = false;

  static ValuePtr none();
  static ValuePtr boolean(bool value);
  static ValuePtr integer(int64_t value);
  static ValuePtr real(double value);
  static ValuePtr string(std::string value);
  static ValuePtr tuple(std::vector<ValuePtr> items);
  static ValuePtr list(std::vector<ValuePtr> items);
  static ValuePtr dict(bool ordered = false);
  static ValuePtr from_view(TensorView view);

  bool is(Kind k) const { return kind == k; }
  // Dict entry with a string key, or nullptr.
  const Value* find(std::string_view key) const;
  // Appends a dict entry with a string key.
  void set(std::string key, ValuePtr value);
  // "dict", "int", ... for messages.
  const char* kind_name() const;
};

// The bytes of storage record `key`, which the pickle says holds `numel` elements of `dtype`
// (the reader checks the size it gets), or an error (missing record, corrupt record).
using StorageLoader = std::function<Expected<std::span<const uint8_t>>(
    const std::string& key, Dtype dtype, int64_t numel)>;

// Parses a pickle; errors are "<context>: <cause> at byte <offset>". A storage's record must
// hold exactly numel elements of its dtype.
Expected<ValuePtr> unpickle(std::span<const uint8_t> bytes, const StorageLoader& load_storage,
                            const std::string& context);

// A storage record, as the writer emits it.
struct StorageRecord {
  std::string key;      // record name under data/
  StoragePtr storage;
};

// Serialises `root` in torch.save's protocol-2 layout: tensors become _rebuild_tensor_v2 calls on
// persistent storages, appended to `storages` (keys "0", "1", ..., one per distinct Storage).
// Readable by Python's torch.load (with the archive of torch_archive.h) and by unpickle().
std::vector<uint8_t> pickle(const Value& root, std::vector<StorageRecord>* storages);

}  // namespace jp::serialize::pickle
