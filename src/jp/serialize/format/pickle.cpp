#include "jp/serialize/format/pickle.h"

#include <array>
#include <bit>
#include <cstdio>
#include <cstring>
#include <map>
#include <optional>
#include <stdexcept>
#include <unordered_map>

#include "jp/core/check.h"

namespace jp::serialize::pickle {

namespace {

// ---- dtype <-> storage / dtype globals ----

struct DtypeName {
  Dtype dtype;
  size_t size;
  const char* storage;  // torch.<storage>
  const char* dtype_name;  // torch.<dtype_name>
};

constexpr std::array<DtypeName, 10> kDtypes = {{
    {Dtype::kFloat32, 4, "FloatStorage", "float32"},
    {Dtype::kFloat64, 8, "DoubleStorage", "float64"},
    {Dtype::kFloat16, 2, "HalfStorage", "float16"},
    {Dtype::kBFloat16, 2, "BFloat16Storage", "bfloat16"},
    {Dtype::kInt64, 8, "LongStorage", "int64"},
    {Dtype::kInt32, 4, "IntStorage", "int32"},
    {Dtype::kInt16, 2, "ShortStorage", "int16"},
    {Dtype::kInt8, 1, "CharStorage", "int8"},
    {Dtype::kUInt8, 1, "ByteStorage", "uint8"},
    {Dtype::kBool, 1, "BoolStorage", "bool"},
}};

std::optional<Dtype> storage_dtype(const std::string& global) {
  if (global == "torch.UntypedStorage") return Dtype::kUInt8;
  for (const auto& entry : kDtypes) {
    if (global == std::string("torch.") + entry.storage) return entry.dtype;
  }
  return std::nullopt;
}

bool is_dtype_global(const std::string& global) {
  for (const auto& entry : kDtypes) {
    if (global == std::string("torch.") + entry.dtype_name) return true;
  }
  return false;
}

const char* storage_name(Dtype dtype) {
  for (const auto& entry : kDtypes) {
    if (entry.dtype == dtype) return entry.storage;
  }
  return nullptr;
}

constexpr const char* kOrderedDict = "collections.OrderedDict";
constexpr const char* kRebuildTensor = "torch._utils._rebuild_tensor_v2";
constexpr const char* kRebuildParameter = "torch._utils._rebuild_parameter";
// TorchScript's pickler (torch::pickle_save) tags typed containers; the tags carry no data.
constexpr const char* kRestoreTypeTag = "torch.jit._pickle.restore_type_tag";
bool is_typed_list_builder(const std::string& global) {
  return global == "torch.jit._pickle.build_intlist" ||
         global == "torch.jit._pickle.build_doublelist" ||
         global == "torch.jit._pickle.build_boollist" ||
         global == "torch.jit._pickle.build_tensorlist";
}

ValuePtr make(Value::Kind kind) {
  auto v = std::make_shared<Value>();
  v->kind = kind;
  return v;
}

// ---- reader ----

class ParseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Unpickler {
 public:
  Unpickler(std::span<const uint8_t> bytes, const StorageLoader& loader)
      : bytes_(bytes), loader_(loader) {}

  ValuePtr run();
  size_t offset() const { return op_offset_; }

 private:
  // Limits against hostile input: stack, nesting and memo size.
  static constexpr size_t kMaxStack = size_t{1} << 22;
  static constexpr uint32_t kMaxDepth = 512;
  static constexpr size_t kMaxMemo = size_t{1} << 24;

  [[noreturn]] void fail(const std::string& message) const { throw ParseError(message); }

  const uint8_t* take(size_t n) {
    if (n > bytes_.size() - pos_) fail("truncated pickle (needs " + std::to_string(n) + " bytes)");
    const uint8_t* p = bytes_.data() + pos_;
    pos_ += n;
    return p;
  }
  uint8_t u8() { return *take(1); }
  uint32_t u32le() {
    const uint8_t* p = take(4);
    return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
           (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
  }
  std::string line() {
    const size_t start = pos_;
    while (pos_ < bytes_.size() && bytes_[pos_] != '\n') ++pos_;
    if (pos_ >= bytes_.size()) fail("truncated pickle (GLOBAL name without newline)");
    std::string text(reinterpret_cast<const char*>(bytes_.data() + start), pos_ - start);
    ++pos_;
    return text;
  }

  void push(ValuePtr v) {
    if (stack_.size() >= kMaxStack) fail("pickle stack too deep");
    stack_.push_back(std::move(v));
  }
  ValuePtr pop() {
    if (stack_.empty() || (!marks_.empty() && stack_.size() <= marks_.back())) {
      fail("pickle stack underflow");
    }
    auto v = std::move(stack_.back());
    stack_.pop_back();
    return v;
  }
  ValuePtr& top() {
    if (stack_.empty() || (!marks_.empty() && stack_.size() <= marks_.back())) {
      fail("pickle stack underflow");
    }
    return stack_.back();
  }
  std::vector<ValuePtr> pop_to_mark() {
    if (marks_.empty()) fail("no MARK on the pickle stack");
    const size_t mark = marks_.back();
    marks_.pop_back();
    std::vector<ValuePtr> items(std::make_move_iterator(stack_.begin() + static_cast<long>(mark)),
                                std::make_move_iterator(stack_.end()));
    stack_.resize(mark);
    return items;
  }
  void memo_put(uint32_t idx) {
    if (idx >= kMaxMemo) fail("memo index " + std::to_string(idx) + " too large");
    memo_[idx] = top();
  }
  void memo_get(uint32_t idx) {
    auto it = memo_.find(idx);
    if (it == memo_.end()) fail("memo index " + std::to_string(idx) + " was never stored");
    push(it->second);
  }

  // `child` goes into `parent` (a new tuple, or a list or dict not yet held by another).
  void adopt(Value& parent, const ValuePtr& child);
  ValuePtr make_tuple(std::vector<ValuePtr> items);
  void add_items(const ValuePtr& target, std::vector<ValuePtr> items, const char* op);
  void set_items(const ValuePtr& target, std::vector<ValuePtr> items, const char* op);
  ValuePtr reduce(const ValuePtr& callable, const ValuePtr& args);
  ValuePtr persistent_load(const ValuePtr& pid);
  ValuePtr rebuild_tensor(const std::vector<ValuePtr>& args);

  std::span<const uint8_t> bytes_;
  const StorageLoader& loader_;
  size_t pos_ = 0;
  size_t op_offset_ = 0;
  std::vector<ValuePtr> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint32_t, ValuePtr> memo_;
  std::map<std::string, ValuePtr> storages_;
  // Per-dict key index, so that SETITEMS stays linear on large (or hostile) dicts. The dict is
  // kept alive with its index, so that its address is never reused by another.
  struct DictIndex {
    ValuePtr dict;
    std::unordered_map<std::string, size_t> slots;
  };
  std::unordered_map<const Value*, DictIndex> dict_index_;
};

void Unpickler::adopt(Value& parent, const ValuePtr& child) {
  if (child->depth >= kMaxDepth) fail("pickle nesting deeper than " + std::to_string(kMaxDepth));
  parent.depth = std::max(parent.depth, child->depth + 1);
  if (child.get() == &parent) fail("a container that holds itself (cycles are not supported)");
  child->held = true;
}

ValuePtr Unpickler::make_tuple(std::vector<ValuePtr> items) {
  auto tuple = Value::tuple({});
  for (const auto& item : items) adopt(*tuple, item);
  tuple->items = std::move(items);
  return tuple;
}

void Unpickler::add_items(const ValuePtr& target, std::vector<ValuePtr> items, const char* op) {
  if (!target->is(Value::Kind::kList)) {
    fail(std::string(op) + " on a " + target->kind_name() + ", expected a list");
  }
  if (target->held) fail(std::string(op) + " on a list that another container holds");
  for (auto& item : items) {
    adopt(*target, item);
    target->items.push_back(std::move(item));
  }
}

void Unpickler::set_items(const ValuePtr& target, std::vector<ValuePtr> items, const char* op) {
  if (!target->is(Value::Kind::kDict)) {
    fail(std::string(op) + " on a " + target->kind_name() + ", expected a dict");
  }
  if (target->held) fail(std::string(op) + " on a dict that another container holds");
  if (items.size() % 2 != 0) fail(std::string(op) + " with an odd number of items");
  auto& index = dict_index_[target.get()];
  index.dict = target;
  for (size_t idx = 0; idx < items.size(); idx += 2) {
    const auto& key = items[idx];
    if (!key->is(Value::Kind::kString) && !key->is(Value::Kind::kInt)) {
      fail(std::string(op) + ": unsupported dict key type " + key->kind_name());
    }
    adopt(*target, key);
    adopt(*target, items[idx + 1]);
    // Python semantics: a repeated key replaces the value in place.
    std::string slot(1, key->is(Value::Kind::kString) ? 's' : 'i');
    slot.append(key->is(Value::Kind::kString) ? key->string_value
                                              : std::to_string(key->int_value));
    auto [it, inserted] = index.slots.emplace(slot, target->entries.size());
    if (inserted) {
      target->entries.emplace_back(key, items[idx + 1]);
    } else {
      target->entries[it->second].second = items[idx + 1];
    }
  }
}

ValuePtr Unpickler::persistent_load(const ValuePtr& pid) {
  if (!pid->is(Value::Kind::kTuple) || pid->items.size() != 5 ||
      !pid->items[0]->is(Value::Kind::kString) || pid->items[0]->string_value != "storage") {
    fail("unsupported persistent id (expected ('storage', type, key, location, numel))");
  }
  const auto& type = pid->items[1];
  const auto& key = pid->items[2];
  const auto& location = pid->items[3];
  const auto& numel = pid->items[4];
  if (!type->is(Value::Kind::kGlobal) || !key->is(Value::Kind::kString) ||
      !location->is(Value::Kind::kString) || !numel->is(Value::Kind::kInt)) {
    fail("malformed storage persistent id");
  }
  const auto dtype = storage_dtype(type->string_value);
  if (!dtype) fail("unsupported storage type " + type->string_value);
  if (numel->int_value < 0) fail("negative storage size");
  if (auto it = storages_.find(key->string_value); it != storages_.end()) {
    const Storage& known = *it->second->tensor.storage;
    if (known.dtype != *dtype || known.numel != numel->int_value) {
      fail("storage '" + key->string_value + "' referenced with different types/sizes");
    }
    return it->second;
  }
  auto data = loader_(key->string_value, *dtype, numel->int_value);
  if (!data) fail(data.error());
  const size_t element = element_size(*dtype);
  const std::span<const uint8_t> record = *data;
  if (record.size() % element != 0 ||
      record.size() / element != static_cast<uint64_t>(numel->int_value)) {
    fail("storage record 'data/" + key->string_value + "' has " + std::to_string(record.size()) +
         " bytes, expected " + std::to_string(numel->int_value) + " x " + dtype_name(*dtype));
  }
  auto owned = std::make_shared<Storage>();
  owned->dtype = *dtype;
  owned->numel = numel->int_value;
  owned->location = location->string_value;
  owned->bytes.assign(record.begin(), record.end());
  auto storage = make(Value::Kind::kStorage);
  storage->tensor.storage = std::move(owned);
  storages_[key->string_value] = storage;
  return storage;
}

std::vector<int64_t> int_tuple(const Value& v, const char* what) {
  if (!v.is(Value::Kind::kTuple)) throw ParseError(std::string(what) + " is not a tuple");
  std::vector<int64_t> out;
  for (const auto& item : v.items) {
    if (!item->is(Value::Kind::kInt)) throw ParseError(std::string(what) + " holds a non-int");
    out.push_back(item->int_value);
  }
  return out;
}

ValuePtr Unpickler::rebuild_tensor(const std::vector<ValuePtr>& args) {
  // _rebuild_tensor_v2(storage, storage_offset, size, stride, requires_grad, backward_hooks[,
  // metadata])
  if (args.size() != 6 && args.size() != 7) fail("_rebuild_tensor_v2 expects 6 or 7 arguments");
  const auto& storage = args[0];
  if (!storage->is(Value::Kind::kStorage)) fail("_rebuild_tensor_v2: first argument not a storage");
  if (!args[1]->is(Value::Kind::kInt) || !args[4]->is(Value::Kind::kBool)) {
    fail("_rebuild_tensor_v2: bad offset/requires_grad");
  }
  if (!args[5]->is(Value::Kind::kDict) || !args[5]->entries.empty()) {
    fail("_rebuild_tensor_v2: backward hooks are not supported");
  }
  const int64_t offset = args[1]->int_value;
  auto size = int_tuple(*args[2], "tensor size");
  auto stride = int_tuple(*args[3], "tensor stride");
  if (size.size() != stride.size()) fail("tensor size and stride differ in rank");
  const StoragePtr& data = storage->tensor.storage;
  const int64_t numel = data->numel;
  // The last element addressed, and the element count, without overflow.
  int64_t last = 0;
  int64_t count = 1;
  for (size_t d = 0; d < size.size(); ++d) {
    if (size[d] < 0 || stride[d] < 0) fail("negative tensor size or stride");
    if (size[d] == 0) {
      count = 0;
      continue;
    }
    int64_t span = 0;
    if (__builtin_mul_overflow(size[d] - 1, stride[d], &span) ||
        __builtin_add_overflow(last, span, &last)) {
      fail("tensor extent overflows");
    }
    if (count != 0 && __builtin_mul_overflow(count, size[d], &count)) {
      fail("tensor element count overflows");
    }
  }
  int64_t end = 0;  // one past the last element addressed
  if (offset < 0 || (count != 0 && (__builtin_add_overflow(offset, last, &end) || end >= numel))) {
    fail("tensor view [offset " + std::to_string(offset) + "] exceeds its storage of " +
         std::to_string(numel) + " elements");
  }
  TensorView view;
  view.storage = data;
  view.offset = count == 0 ? 0 : offset;
  view.sizes = std::move(size);
  view.strides = std::move(stride);
  auto tensor = Value::from_view(std::move(view));
  return tensor;
}

ValuePtr Unpickler::reduce(const ValuePtr& callable, const ValuePtr& args) {
  if (!callable->is(Value::Kind::kGlobal)) fail("REDUCE on a non-callable");
  if (!args->is(Value::Kind::kTuple)) fail("REDUCE arguments are not a tuple");
  const std::string& name = callable->string_value;
  if (name == kOrderedDict) {
    if (!args->items.empty()) fail("OrderedDict(...) with arguments is not supported");
    return Value::dict(/*ordered=*/true);
  }
  if (name == kRebuildTensor) return rebuild_tensor(args->items);
  if (name == kRestoreTypeTag) {
    // restore_type_tag(value, "Dict[str, Tensor]")
    if (args->items.size() != 2 || !args->items[1]->is(Value::Kind::kString)) {
      fail("malformed restore_type_tag");
    }
    return args->items[0];
  }
  if (is_typed_list_builder(name)) {
    if (args->items.size() != 1 || !args->items[0]->is(Value::Kind::kList)) {
      fail("malformed " + name);
    }
    return args->items[0];
  }
  if (name == kRebuildParameter) {
    // _rebuild_parameter(data, requires_grad, backward_hooks)
    if (args->items.size() != 3 || !args->items[0]->is(Value::Kind::kTensor)) {
      fail("malformed _rebuild_parameter");
    }
    return args->items[0];
  }
  fail("unsupported callable " + name);
}

ValuePtr Unpickler::run() {
  while (true) {
    op_offset_ = pos_;
    const uint8_t op = u8();
    switch (op) {
      case 0x80: {  // PROTO
        const uint8_t proto = u8();
        if (proto != 2) {
          fail("pickle protocol " + std::to_string(proto) +
               " is not supported (torch.save writes protocol 2)");
        }
        break;
      }
      case '.': {  // STOP
        if (stack_.size() != 1 || !marks_.empty()) fail("STOP with a malformed stack");
        return stack_.back();
      }
      case '(': marks_.push_back(stack_.size()); break;                       // MARK
      case '0': pop(); break;                                                  // POP
      case '1': pop_to_mark(); break;                                          // POP_MARK
      case '2': push(top()); break;                                            // DUP
      case 'N': push(Value::none()); break;                                    // NONE
      case 0x88: push(Value::boolean(true)); break;                            // NEWTRUE
      case 0x89: push(Value::boolean(false)); break;                           // NEWFALSE
      case 'K': push(Value::integer(u8())); break;                             // BININT1
      case 'M': {                                                              // BININT2
        const uint8_t* p = take(2);
        push(Value::integer(p[0] | (p[1] << 8)));
        break;
      }
      case 'J': push(Value::integer(static_cast<int32_t>(u32le()))); break;   // BININT
      case 0x8a: {                                                             // LONG1
        const uint8_t n = u8();
        if (n > 8) fail("LONG1 integer wider than 64 bits");
        const uint8_t* p = take(n);
        uint64_t value = 0;
        for (int idx = 0; idx < n; ++idx) value |= static_cast<uint64_t>(p[idx]) << (8 * idx);
        if (n > 0 && n < 8 && (p[n - 1] & 0x80)) value |= ~uint64_t{0} << (8 * n);  // sign
        push(Value::integer(static_cast<int64_t>(value)));
        break;
      }
      case 'G': {                                                              // BINFLOAT
        const uint8_t* p = take(8);
        uint64_t bits = 0;
        for (int idx = 0; idx < 8; ++idx) bits = (bits << 8) | p[idx];  // big-endian
        push(Value::real(std::bit_cast<double>(bits)));
        break;
      }
      case 'X': {                                                              // BINUNICODE
        const uint32_t n = u32le();
        const uint8_t* p = take(n);
        push(Value::string(std::string(reinterpret_cast<const char*>(p), n)));
        break;
      }
      case ')': push(make_tuple({})); break;                                 // EMPTY_TUPLE
      case 't': push(make_tuple(pop_to_mark())); break;                      // TUPLE
      case 0x85: {                                                             // TUPLE1
        auto a = pop();
        push(make_tuple({a}));
        break;
      }
      case 0x86: {                                                             // TUPLE2
        auto b = pop();
        auto a = pop();
        push(make_tuple({a, b}));
        break;
      }
      case 0x87: {                                                             // TUPLE3
        auto c = pop();
        auto b = pop();
        auto a = pop();
        push(make_tuple({a, b, c}));
        break;
      }
      case ']': push(Value::list({})); break;                                  // EMPTY_LIST
      case 'a': {                                                              // APPEND
        auto item = pop();
        add_items(top(), {item}, "APPEND");
        break;
      }
      case 'e': {                                                              // APPENDS
        auto items = pop_to_mark();
        add_items(top(), std::move(items), "APPENDS");
        break;
      }
      case '}': push(Value::dict()); break;                                    // EMPTY_DICT
      case 's': {                                                              // SETITEM
        auto value = pop();
        auto key = pop();
        set_items(top(), {key, value}, "SETITEM");
        break;
      }
      case 'u': {                                                              // SETITEMS
        auto items = pop_to_mark();
        set_items(top(), std::move(items), "SETITEMS");
        break;
      }
      case 'c': {                                                              // GLOBAL
        const std::string module = line();
        const std::string name = line();
        const std::string full = module + "." + name;
        if (full != kOrderedDict && full != kRebuildTensor && full != kRebuildParameter &&
            full != kRestoreTypeTag && !is_typed_list_builder(full) && !storage_dtype(full) &&
            !is_dtype_global(full)) {
          fail("unsupported global '" + full + "' (not in the allow-list; loading runs no code)");
        }
        auto g = make(Value::Kind::kGlobal);
        g->string_value = full;
        push(g);
        break;
      }
      case 'R': {                                                              // REDUCE
        auto args = pop();
        auto callable = pop();
        push(reduce(callable, args));
        break;
      }
      case 'b': {                                                              // BUILD
        auto state = pop();
        auto& target = top();
        // OrderedDict.__reduce__ state: {'_metadata': ...} (nn.Module.state_dict versions).
        if (!target->is(Value::Kind::kDict) || !target->ordered || !state->is(Value::Kind::kDict)) {
          fail("BUILD is only supported for OrderedDict attributes");
        }
        for (const auto& entry : state->entries) {
          if (!entry.first->is(Value::Kind::kString) || entry.first->string_value != "_metadata") {
            fail("unsupported OrderedDict attribute in BUILD");
          }
        }
        break;
      }
      case 'Q': push(persistent_load(pop())); break;                           // BINPERSID
      case 'q': memo_put(u8()); break;                                         // BINPUT
      case 'r': memo_put(u32le()); break;                                      // LONG_BINPUT
      case 'h': memo_get(u8()); break;                                         // BINGET
      case 'j': memo_get(u32le()); break;                                      // LONG_BINGET
      default: {
        char hex[8];
        std::snprintf(hex, sizeof(hex), "0x%02x", op);
        fail(std::string("unknown pickle opcode ") + hex);
      }
    }
  }
}

// ---- writer ----

class Pickler {
 public:
  explicit Pickler(std::vector<StorageRecord>* storages) : storages_(storages) {}

  std::vector<uint8_t> run(const Value& root) {
    out_.push_back(0x80);
    out_.push_back(2);
    write(root);
    out_.push_back('.');
    return std::move(out_);
  }

 private:
  void byte(uint8_t b) { out_.push_back(b); }
  void bytes(const void* data, size_t n) {
    const auto* p = static_cast<const uint8_t*>(data);
    out_.insert(out_.end(), p, p + n);
  }
  void u32le(uint32_t v) {
    for (int idx = 0; idx < 4; ++idx) byte(static_cast<uint8_t>(v >> (8 * idx)));
  }
  void global(const std::string& module, const std::string& name) {
    byte('c');
    bytes(module.data(), module.size());
    byte('\n');
    bytes(name.data(), name.size());
    byte('\n');
  }
  void string(const std::string& s) {
    JP_CHECK(s.size() <= UINT32_MAX, "pickle: string too long");
    byte('X');
    u32le(static_cast<uint32_t>(s.size()));
    bytes(s.data(), s.size());
  }
  void integer(int64_t v) {
    if (v >= 0 && v < 256) {
      byte('K');
      byte(static_cast<uint8_t>(v));
    } else if (v >= 0 && v < 65536) {
      byte('M');
      byte(static_cast<uint8_t>(v));
      byte(static_cast<uint8_t>(v >> 8));
    } else if (v >= INT32_MIN && v <= INT32_MAX) {
      byte('J');
      u32le(static_cast<uint32_t>(static_cast<int32_t>(v)));
    } else {
      // LONG1 with the minimal two's-complement width, as Python writes it.
      uint8_t buf[8];
      const auto u = static_cast<uint64_t>(v);
      for (int idx = 0; idx < 8; ++idx) buf[idx] = static_cast<uint8_t>(u >> (8 * idx));
      int n = 8;
      while (n > 1 && ((buf[n - 1] == 0x00 && !(buf[n - 2] & 0x80)) ||
                       (buf[n - 1] == 0xff && (buf[n - 2] & 0x80)))) {
        --n;
      }
      byte(0x8a);
      byte(static_cast<uint8_t>(n));
      bytes(buf, static_cast<size_t>(n));
    }
  }
  void real(double v) {
    const auto bits = std::bit_cast<uint64_t>(v);
    byte('G');
    for (int idx = 7; idx >= 0; --idx) byte(static_cast<uint8_t>(bits >> (8 * idx)));
  }
  void tuple_of_ints(const std::vector<int64_t>& values) {
    if (values.empty()) {
      byte(')');
      return;
    }
    if (values.size() > 3) byte('(');
    for (int64_t v : values) integer(v);
    byte(values.size() == 1 ? 0x85 : values.size() == 2 ? 0x86 : values.size() == 3 ? 0x87 : 't');
  }
  void empty_ordered_dict() {
    global("collections", "OrderedDict");
    byte(')');
    byte('R');
  }
  void tensor(const TensorView& view) {
    JP_CHECK(view.storage != nullptr, "pickle: a tensor without storage");
    const Storage& data = *view.storage;
    JP_CHECK(data.bytes.size() == static_cast<uint64_t>(data.numel) * element_size(data.dtype),
             "pickle: storage bytes do not match its numel");
    JP_CHECK(view.sizes.size() == view.strides.size(), "pickle: tensor size and stride ranks");
    auto [it, inserted] = keys_.emplace(view.storage.get(), std::to_string(storages_->size()));
    if (inserted) storages_->push_back({it->second, view.storage});
    global("torch._utils", "_rebuild_tensor_v2");
    byte('(');
    // persistent id ('storage', torch.<Type>Storage, key, location, numel)
    byte('(');
    string("storage");
    global("torch", storage_name(data.dtype));
    string(it->second);
    string(data.location);
    integer(data.numel);
    byte('t');
    byte('Q');
    integer(view.offset);
    tuple_of_ints(view.sizes);
    tuple_of_ints(view.strides);
    byte(0x89);  // requires_grad False
    empty_ordered_dict();
    byte('t');
    byte('R');
  }

  void write(const Value& v) {
    switch (v.kind) {
      case Value::Kind::kNone: byte('N'); break;
      case Value::Kind::kBool: byte(v.bool_value ? 0x88 : 0x89); break;
      case Value::Kind::kInt: integer(v.int_value); break;
      case Value::Kind::kFloat: real(v.float_value); break;
      case Value::Kind::kString: string(v.string_value); break;
      case Value::Kind::kTuple:
        if (v.items.empty()) {
          byte(')');
          break;
        }
        byte('(');
        for (const auto& item : v.items) write(*item);
        byte('t');
        break;
      case Value::Kind::kList:
        byte(']');
        if (!v.items.empty()) {
          byte('(');
          for (const auto& item : v.items) write(*item);
          byte('e');
        }
        break;
      case Value::Kind::kDict:
        if (v.ordered) empty_ordered_dict();
        else byte('}');
        if (!v.entries.empty()) {
          byte('(');
          for (const auto& [key, value] : v.entries) {
            write(*key);
            write(*value);
          }
          byte('u');
        }
        break;
      case Value::Kind::kTensor: tensor(v.tensor); break;
      case Value::Kind::kStorage:
      case Value::Kind::kGlobal:
        JP_CHECK(false, "pickle: cannot write a bare ", v.kind_name());
    }
  }

  std::vector<StorageRecord>* storages_;
  std::unordered_map<const Storage*, std::string> keys_;  // one record per distinct storage
  std::vector<uint8_t> out_;
};

}  // namespace

ValuePtr Value::none() { return make(Kind::kNone); }
ValuePtr Value::boolean(bool value) {
  auto v = make(Kind::kBool);
  v->bool_value = value;
  return v;
}
ValuePtr Value::integer(int64_t value) {
  auto v = make(Kind::kInt);
  v->int_value = value;
  return v;
}
ValuePtr Value::real(double value) {
  auto v = make(Kind::kFloat);
  v->float_value = value;
  return v;
}
ValuePtr Value::string(std::string value) {
  auto v = make(Kind::kString);
  v->string_value = std::move(value);
  return v;
}
ValuePtr Value::tuple(std::vector<ValuePtr> items) {
  auto v = make(Kind::kTuple);
  v->items = std::move(items);
  return v;
}
ValuePtr Value::list(std::vector<ValuePtr> items) {
  auto v = make(Kind::kList);
  v->items = std::move(items);
  return v;
}
ValuePtr Value::dict(bool ordered) {
  auto v = make(Kind::kDict);
  v->ordered = ordered;
  return v;
}
ValuePtr Value::from_view(TensorView view) {
  auto v = make(Kind::kTensor);
  v->tensor = std::move(view);
  return v;
}

size_t element_size(Dtype dtype) {
  for (const auto& entry : kDtypes) {
    if (entry.dtype == dtype) return entry.size;
  }
  return 1;
}

const char* dtype_name(Dtype dtype) {
  for (const auto& entry : kDtypes) {
    if (entry.dtype == dtype) return entry.dtype_name;
  }
  return "?";
}

const Value* Value::find(std::string_view key) const {
  for (const auto& [k, value] : entries) {
    if (k->is(Kind::kString) && k->string_value == key) return value.get();
  }
  return nullptr;
}

void Value::set(std::string key, ValuePtr value) {
  entries.emplace_back(Value::string(std::move(key)), std::move(value));
}

const char* Value::kind_name() const {
  switch (kind) {
    case Kind::kNone: return "None";
    case Kind::kBool: return "bool";
    case Kind::kInt: return "int";
    case Kind::kFloat: return "float";
    case Kind::kString: return "str";
    case Kind::kTuple: return "tuple";
    case Kind::kList: return "list";
    case Kind::kDict: return "dict";
    case Kind::kTensor: return "tensor";
    case Kind::kStorage: return "storage";
    case Kind::kGlobal: return "global";
  }
  return "?";
}

Expected<ValuePtr> unpickle(std::span<const uint8_t> bytes, const StorageLoader& load_storage,
                            const std::string& context) {
  Unpickler unpickler(bytes, load_storage);
  try {
    return unpickler.run();
  } catch (const ParseError& error) {
    return Error{context + ": " + error.what() + " at byte " + std::to_string(unpickler.offset())};
  } catch (const std::bad_alloc&) {
    return Error{context + ": out of memory at byte " + std::to_string(unpickler.offset())};
  }
}

std::vector<uint8_t> pickle(const Value& root, std::vector<StorageRecord>* storages) {
  JP_CHECK(storages != nullptr, "pickle: storages must not be null");
  return Pickler(storages).run(root);
}

}  // namespace jp::serialize::pickle
