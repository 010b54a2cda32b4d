// libFuzzer target for the checkpoint reader's torch-free layer (serialize/format/): the zip
// archive, the pickle opcodes with their allow-list and the value tree with storage views.
// Checkpoints are untrusted input (users download them), so any input must either fail with an
// Expected error or give a value tree; a crash, sanitizer report, leak, huge allocation
// (-malloc_limit_mb) or hang is a bug. Two input forms:
//   "PK\x03\x04..."  a whole torch.save archive (zip records, CRCs, data.pkl, storages);
//   anything else    a bare data.pkl, whose storages read as zeros of the size the pickle asks
//                    (the zip's CRC-32 would otherwise stop most mutations of the pickle).
// A tree that reads is written back with our writer and must read again.
//
// With JP_FUZZ_WRITE_SEEDS=<dir> set, start-up first writes a few small archives made by our
// writer, and their data.pkl records, into <dir>; and the data.pkl record of every archive
// listed in JP_FUZZ_ARCHIVES (paths separated by ':', e.g. the reference checkpoint). scripts/fuzz
// uses them as seeds, next to those archives themselves.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "jp/core/check.h"
#include "jp/serialize/format/pickle.h"
#include "jp/serialize/format/torch_archive.h"
#include "jp/serialize/format/zip_archive.h"

namespace {

using jp::serialize::pickle::Dtype;
using jp::serialize::pickle::Storage;
using jp::serialize::pickle::TensorView;
using jp::serialize::pickle::Value;
using jp::serialize::pickle::ValuePtr;

ValuePtr tensor(Dtype dtype, std::vector<int64_t> sizes, std::vector<int64_t> strides,
                int64_t numel, int64_t offset = 0) {
  auto storage = std::make_shared<Storage>();
  storage->dtype = dtype;
  storage->numel = numel;
  storage->bytes.assign(static_cast<size_t>(numel) * jp::serialize::pickle::element_size(dtype),
                        0x3c);
  TensorView view;
  view.storage = storage;
  view.offset = offset;
  view.sizes = std::move(sizes);
  view.strides = std::move(strides);
  return Value::from_view(std::move(view));
}

// Shapes like our checkpoints: a training checkpoint record, a reference {epoch, state_dict,
// opt_state}, a plain state dict, and one of every value kind.
std::vector<ValuePtr> seed_trees() {
  std::vector<ValuePtr> out;
  auto state_dict = Value::dict(/*ordered=*/true);
  state_dict->set("actor_net.groups.0.0.conv1.weight", tensor(Dtype::kFloat32, {4, 3, 2}, {6, 2, 1}, 24));
  state_dict->set("fusion_net.proj.bias", tensor(Dtype::kFloat32, {4}, {1}, 4));
  state_dict->set("num_batches_tracked", tensor(Dtype::kInt64, {}, {}, 1));
  out.push_back(state_dict);

  auto adam = Value::dict();
  auto state = Value::dict();
  auto entry = Value::dict();
  entry->set("step", tensor(Dtype::kFloat32, {}, {}, 1));
  entry->set("exp_avg", tensor(Dtype::kFloat32, {4}, {1}, 4));
  entry->set("exp_avg_sq", tensor(Dtype::kFloat32, {4}, {1}, 4));
  state->entries.emplace_back(Value::integer(0), entry);
  auto group = Value::dict();
  group->set("lr", Value::real(1e-3));
  group->set("betas", Value::tuple({Value::real(0.9), Value::real(0.999)}));
  group->set("amsgrad", Value::boolean(false));
  group->set("params", Value::list({Value::integer(0), Value::integer(1)}));
  adam->set("state", state);
  adam->set("param_groups", Value::list({group}));

  auto reference = Value::dict();
  reference->set("epoch", Value::integer(50));
  reference->set("state_dict", state_dict);
  reference->set("opt_state", adam);
  out.push_back(reference);

  auto ours = Value::dict();
  ours->set("format", Value::string("jointpred.checkpoint"));
  ours->set("format_version", Value::integer(1));
  ours->set("epoch", Value::integer(3));
  ours->set("config", Value::string("model:\n  kind: simpl\n"));
  ours->set("model", state_dict);
  ours->set("optimizer", adam);
  out.push_back(ours);

  auto kinds = Value::dict();
  kinds->set("none", Value::none());
  kinds->set("ints", Value::list({Value::integer(-1), Value::integer(300), Value::integer(70000),
                                  Value::integer(int64_t{1} << 40), Value::integer(INT64_MIN)}));
  kinds->set("tuple", Value::tuple({Value::real(0.5), Value::string("µ"), Value::boolean(true),
                                    Value::tuple({}), Value::tuple({Value::none()})}));
  kinds->set("view", tensor(Dtype::kFloat64, {2, 2}, {1, 3}, 8, 1));
  kinds->set("empty", tensor(Dtype::kBFloat16, {0, 5}, {5, 1}, 0));
  for (const Dtype dtype : {Dtype::kFloat16, Dtype::kInt32, Dtype::kInt16, Dtype::kInt8,
                            Dtype::kUInt8, Dtype::kBool}) {
    kinds->set(jp::serialize::pickle::dtype_name(dtype), tensor(dtype, {3}, {1}, 3));
  }
  out.push_back(kinds);
  return out;
}

void write_bytes(const std::filesystem::path& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) std::abort();
}

void write_seeds(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  int index = 0;
  for (const auto& tree : seed_trees()) {
    write_bytes(dir / ("seed_" + std::to_string(index) + ".pt"),
                jp::serialize::torch_archive_bytes(*tree));
    std::vector<jp::serialize::pickle::StorageRecord> storages;
    write_bytes(dir / ("seed_" + std::to_string(index) + ".pkl"),
                jp::serialize::pickle::pickle(*tree, &storages));
    ++index;
  }
  const char* archives = std::getenv("JP_FUZZ_ARCHIVES");
  std::string list = archives != nullptr ? archives : "";
  for (size_t start = 0; start < list.size();) {
    size_t end = list.find(':', start);
    if (end == std::string::npos) end = list.size();
    const std::filesystem::path path = list.substr(start, end - start);
    start = end + 1;
    std::ifstream in(path, std::ios::binary);
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                     std::istreambuf_iterator<char>());
    auto zip = jp::serialize::ZipReader::open(bytes, path.string());
    if (!zip) continue;
    auto pkl = zip->get("data.pkl");
    if (!pkl) continue;
    write_bytes(dir / (path.filename().string() + ".data.pkl"),
                std::vector<uint8_t>(pkl->begin(), pkl->end()));
  }
}

// Visits every node once (the tree may share subtrees) and counts the nodes a writer would
// emit, saturating at `cap`.
uint64_t expanded_size(const Value& v, std::unordered_map<const Value*, uint64_t>& memo,
                       uint64_t cap) {
  if (auto it = memo.find(&v); it != memo.end()) return it->second;
  uint64_t n = 1;
  auto add = [&](const ValuePtr& child) {
    n += expanded_size(*child, memo, cap);
    if (n > cap) n = cap;
  };
  for (const auto& item : v.items) add(item);
  for (const auto& [key, value] : v.entries) {
    add(key);
    add(value);
  }
  if (v.is(Value::Kind::kTensor) && v.tensor.storage == nullptr) std::abort();
  (void)v.kind_name();
  memo[&v] = n;
  return n;
}

// Storages of a bare pickle: zeros, up to 1 MiB.
std::vector<uint8_t>& zeros() {
  static std::vector<uint8_t> buffer(size_t{1} << 20, 0);
  return buffer;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = std::getenv("JP_FUZZ_WRITE_SEEDS"); dir != nullptr && *dir != '\0') {
    write_seeds(dir);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> input(data, size);
  jp::Expected<ValuePtr> root = jp::Error{"unset"};
  if (size >= 4 && std::memcmp(data, "PK\x03\x04", 4) == 0) {
    root = jp::serialize::read_torch_archive_bytes(input, "fuzz.pt");
  } else {
    root = jp::serialize::pickle::unpickle(
        input,
        [](const std::string&, Dtype dtype,
           int64_t numel) -> jp::Expected<std::span<const uint8_t>> {
          const size_t element = jp::serialize::pickle::element_size(dtype);
          if (numel < 0 || static_cast<uint64_t>(numel) > zeros().size() / element) {
            return jp::Error{"storage too large for the fuzzer"};
          }
          return std::span<const uint8_t>(zeros()).first(static_cast<size_t>(numel) * element);
        },
        "fuzz.pkl");
  }
  if (!root) {
    if (root.error().empty()) std::abort();  // every error says what went wrong
    return 0;
  }
  std::unordered_map<const Value*, uint64_t> memo;
  if (expanded_size(**root, memo, 200000) >= 200000) return 0;
  // What reads writes back and reads again (bare globals and storages are not writable values).
  std::vector<uint8_t> bytes;
  try {
    bytes = jp::serialize::torch_archive_bytes(**root);
  } catch (const jp::ContractError&) {
    return 0;
  }
  auto again = jp::serialize::read_torch_archive_bytes(bytes, "rewritten.pt");
  if (!again) {
    std::fprintf(stderr, "rewritten tree does not read back: %s\n", again.error().c_str());
    std::abort();
  }
  return 0;
}
