// Unit tests of the torch.save reader/writer, state dicts and the checkpoint records (no shared
// data needed).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>
#include <random>

#include "jp/models/simpl/simpl_model.h"
#include "jp/serialize/checkpoint.h"
#include "jp/serialize/format/torch_archive.h"
#include "jp/serialize/format/zip_archive.h"
#include "jp/serialize/tensor_value.h"
#include "support/shared_dir.h"

namespace jp::serialize {
namespace {

using pickle::Value;
using pickle::ValuePtr;
using Kind = pickle::Value::Kind;
using namespace std::string_literals;  // hand-written pickles contain NUL bytes

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Deep structural equality (tensors: dtype, shape and values).
bool same(const Value& a, const Value& b) {
  if (a.kind != b.kind) return false;
  switch (a.kind) {
    case Kind::kNone: return true;
    case Kind::kBool: return a.bool_value == b.bool_value;
    case Kind::kInt: return a.int_value == b.int_value;
    case Kind::kFloat: return std::bit_cast<uint64_t>(a.float_value) ==
                              std::bit_cast<uint64_t>(b.float_value);
    case Kind::kString: return a.string_value == b.string_value;
    case Kind::kTuple:
    case Kind::kList:
      if (a.items.size() != b.items.size()) return false;
      for (size_t i = 0; i < a.items.size(); ++i) {
        if (!same(*a.items[i], *b.items[i])) return false;
      }
      return true;
    case Kind::kDict:
      if (a.ordered != b.ordered || a.entries.size() != b.entries.size()) return false;
      for (size_t i = 0; i < a.entries.size(); ++i) {
        if (!same(*a.entries[i].first, *b.entries[i].first) ||
            !same(*a.entries[i].second, *b.entries[i].second)) {
          return false;
        }
      }
      return true;
    case Kind::kTensor: {
      const auto ta = to_tensor(a), tb = to_tensor(b);
      return ta.scalar_type() == tb.scalar_type() && ta.sizes() == tb.sizes() &&
             torch::equal(ta, tb);
    }
    default: return false;
  }
}

ValuePtr sample_tree() {
  auto root = Value::dict();
  root->set("none", Value::none());
  root->set("true", Value::boolean(true));
  root->set("false", Value::boolean(false));
  auto ints = Value::list({});
  for (int64_t v : {int64_t{0}, int64_t{1}, int64_t{255}, int64_t{256}, int64_t{65535},
                    int64_t{65536}, int64_t{-1}, int64_t{-129}, int64_t{2147483647},
                    int64_t{-2147483648LL}, int64_t{2147483648LL}, int64_t{-2147483649LL},
                    INT64_MAX, INT64_MIN, int64_t{1} << 40}) {
    ints->items.push_back(Value::integer(v));
  }
  root->set("ints", ints);
  root->set("floats", Value::tuple({Value::real(0.1), Value::real(-1e300), Value::real(1e-8)}));
  root->set("unicode", Value::string("µ-weg → ü"));
  for (int n = 0; n <= 5; ++n) {
    std::vector<ValuePtr> items;
    for (int i = 0; i < n; ++i) items.push_back(Value::integer(i));
    root->set("tuple" + std::to_string(n), Value::tuple(items));
  }
  auto ordered = Value::dict(/*ordered=*/true);
  ordered->set("b", tensor_value(torch::arange(6, torch::kFloat32).view({2, 3})));
  ordered->set("a", tensor_value(torch::tensor(3.5, torch::kFloat64)));  // 0-d
  root->set("ordered", ordered);
  auto by_int = Value::dict();
  by_int->entries.emplace_back(Value::integer(7), Value::string("seven"));
  by_int->entries.emplace_back(Value::integer(-3), Value::list({Value::none()}));
  root->set("by_int", by_int);
  auto tensors = Value::list({});
  tensors->items.push_back(tensor_value(torch::randn({3, 4}).t()));  // non-contiguous
  tensors->items.push_back(tensor_value(torch::zeros({0, 5})));
  tensors->items.push_back(tensor_value(torch::tensor({1, -2, 3}, torch::kInt64)));
  tensors->items.push_back(tensor_value(torch::tensor({1, 0, 1}, torch::kBool)));
  tensors->items.push_back(tensor_value(torch::tensor({-7, 9}, torch::kInt16)));
  tensors->items.push_back(tensor_value(torch::randn({4}).to(torch::kFloat16)));
  tensors->items.push_back(tensor_value(torch::randn({2, 2}).to(torch::kBFloat16)));
  tensors->items.push_back(tensor_value(torch::tensor({250}, torch::kUInt8)));
  root->set("tensors", tensors);
  return root;
}

TEST(TorchArchiveTest, RoundTripsEverySupportedValue) {
  const auto root = sample_tree();
  const auto bytes = torch_archive_bytes(*root);
  auto back = read_torch_archive_bytes(bytes, "mem");
  ASSERT_TRUE(back) << back.error();
  EXPECT_TRUE(same(*root, **back));
}

// A checkpoint saved from GPU tensors (storage location "cuda:0", as the reference's own GPU
// training writes them) is read onto the CPU with the same values, on any build: the bytes do
// not depend on the device; the location is kept as read.
TEST(TorchArchiveTest, CudaStorageLocationsAreReadOntoTheCpu) {
  auto root = Value::dict(/*ordered=*/true);
  const auto w = torch::randn({4, 3});
  root->set("w", tensor_value(w, "cuda:0"));
  const auto dir = jp::testing::make_temp_dir("jp-cuda-location");
  ASSERT_TRUE(write_torch_archive(dir / "gpu.pt", *root));
  auto back = read_torch_archive(dir / "gpu.pt");
  ASSERT_TRUE(back) << back.error();
  const Value* read = (*back)->find("w");
  ASSERT_NE(read, nullptr);
  EXPECT_EQ(read->tensor.storage->location, "cuda:0");
  EXPECT_TRUE(to_tensor(*read).device().is_cpu());
  EXPECT_TRUE(torch::equal(to_tensor(*read), w));
  auto state = read_state_dict_file(dir / "gpu.pt");
  ASSERT_TRUE(state) << state.error();
  EXPECT_TRUE(torch::equal(state->at(0).second, w));
}

TEST(TorchArchiveTest, LibTorchReadsWhatWeWrite) {
  // An independent reader (LibTorch's torch::pickle_load) on our writer's output.
  auto root = Value::dict();
  root->set("w", tensor_value(torch::randn({5, 3})));
  root->set("n", Value::integer(70000));
  root->set("s", Value::string("text"));
  root->set("f", Value::real(0.25));
  const auto bytes = torch_archive_bytes(*root);
  const std::vector<char> chars(bytes.begin(), bytes.end());
  const auto dict = torch::pickle_load(chars).toGenericDict();
  EXPECT_TRUE(torch::equal(dict.at("w").toTensor(), to_tensor(*root->find("w"))));
  EXPECT_EQ(dict.at("n").toInt(), 70000);
  EXPECT_EQ(dict.at("s").toStringRef(), "text");
  EXPECT_EQ(dict.at("f").toDouble(), 0.25);
}

TEST(TorchArchiveTest, ReadsWhatLibTorchWrites) {
  c10::Dict<std::string, torch::Tensor> dict;
  dict.insert("a", torch::randn({2, 3}));
  dict.insert("b", torch::arange(4, torch::kInt64));
  const auto chars = torch::pickle_save(dict);
  const std::vector<uint8_t> bytes(chars.begin(), chars.end());
  auto back = read_torch_archive_bytes(bytes, "pickle_save");
  ASSERT_TRUE(back) << back.error();
  EXPECT_TRUE(torch::equal(to_tensor(*(*back)->find("a")), dict.at("a")));
  EXPECT_TRUE(torch::equal(to_tensor(*(*back)->find("b")), dict.at("b")));
}

// A pickle by hand: PROTO 2, then `body`, then STOP.
std::vector<uint8_t> raw_pickle(const std::string& body) {
  const std::string text = "\x80\x02"s + body + ".";
  return std::vector<uint8_t>(text.begin(), text.end());
}

Expected<ValuePtr> parse(const std::vector<uint8_t>& bytes) {
  static const std::vector<uint8_t> zeros(1 << 16, 0);
  return pickle::unpickle(
      bytes,
      [](const std::string& key, pickle::Dtype dtype,
         int64_t numel) -> Expected<std::span<const uint8_t>> {
        if (key == "missing") return Error{"storage record 'data/missing' is missing"};
        return std::span<const uint8_t>(zeros).first(static_cast<size_t>(numel) *
                                                     pickle::element_size(dtype));
      },
      "file.ckpt: data.pkl");
}

TEST(UnpicklerTest, RejectsUnknownOpcodesAndGlobalsWithClearErrors) {
  auto frame = parse(raw_pickle("\x95"));
  ASSERT_FALSE(frame);
  EXPECT_TRUE(contains(frame.error(), "file.ckpt: data.pkl: unknown pickle opcode 0x95 at byte 2"))
      << frame.error();
  std::vector<uint8_t> proto4 = {0x80, 4, 'N', '.'};
  auto p4 = parse(proto4);
  ASSERT_FALSE(p4);
  EXPECT_TRUE(contains(p4.error(), "protocol 4")) << p4.error();
  auto evil = parse(raw_pickle("cos\nsystem\n"));
  ASSERT_FALSE(evil);
  EXPECT_TRUE(contains(evil.error(), "unsupported global 'os.system'")) << evil.error();
  auto underflow = parse(raw_pickle("t"));
  ASSERT_FALSE(underflow);
  EXPECT_TRUE(contains(underflow.error(), "MARK")) << underflow.error();
  auto bad_memo = parse(raw_pickle("h\x05"s));
  ASSERT_FALSE(bad_memo);
  EXPECT_TRUE(contains(bad_memo.error(), "memo")) << bad_memo.error();
  auto two_values = parse(raw_pickle("NN"));
  ASSERT_FALSE(two_values);
  auto ok = parse(raw_pickle("}q\x00(X\x01\x00\x00\x00kK\x07u"s));
  ASSERT_TRUE(ok) << ok.error();
  EXPECT_EQ((*ok)->find("k")->int_value, 7);
}

std::string tensor_pickle(const std::string& key, int numel, int offset, int size) {
  // _rebuild_tensor_v2(('storage', torch.FloatStorage, key, 'cpu', numel), offset, (size,),
  //                    (1,), False, OrderedDict())
  std::string s = "ctorch._utils\n_rebuild_tensor_v2\n((X\x07\x00\x00\x00storage"s;
  s += "ctorch\nFloatStorage\nX";
  s += std::string(1, static_cast<char>(key.size())) + std::string(3, '\0') + key;
  s += "X\x03\x00\x00\x00" "cpu"s + "K" + std::string(1, static_cast<char>(numel));
  s += "tQK" + std::string(1, static_cast<char>(offset)) + "K" +
       std::string(1, static_cast<char>(size)) + "\x85K\x01\x85\x89" +
       "ccollections\nOrderedDict\n)Rt" + "R";
  return s;
}

TEST(UnpicklerTest, ChecksTensorViewsAndStorages) {
  auto good = parse(raw_pickle(tensor_pickle("0", 6, 2, 4)));
  ASSERT_TRUE(good) << good.error();
  EXPECT_EQ((*good)->tensor.sizes, (std::vector<int64_t>{4}));
  EXPECT_EQ(to_tensor(**good).sizes(), (std::vector<int64_t>{4}));
  auto too_big = parse(raw_pickle(tensor_pickle("0", 6, 3, 4)));
  ASSERT_FALSE(too_big);
  EXPECT_TRUE(contains(too_big.error(), "exceeds its storage")) << too_big.error();
  auto missing = parse(raw_pickle(tensor_pickle("missing", 6, 0, 4)));
  ASSERT_FALSE(missing);
  EXPECT_TRUE(contains(missing.error(), "data/missing")) << missing.error();
}

TEST(UnpicklerTest, EveryTruncationIsAnErrorNotACrash) {
  std::vector<pickle::StorageRecord> storages;
  const auto bytes = pickle::pickle(*sample_tree(), &storages);
  for (size_t len = 0; len + 1 < bytes.size(); ++len) {
    const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(len));
    auto result = parse(cut);
    EXPECT_FALSE(result) << "prefix of " << len << " bytes parsed";
  }
}

TEST(TorchArchiveTest, CorruptArchivesGiveErrorsNotCrashes) {
  const auto bytes = torch_archive_bytes(*sample_tree());
  for (size_t len : {size_t{0}, size_t{1}, size_t{22}, bytes.size() / 3, bytes.size() / 2,
                     bytes.size() - 23, bytes.size() - 1}) {
    const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(len));
    auto result = read_torch_archive_bytes(cut, "cut.pt");
    ASSERT_FALSE(result) << len;
    EXPECT_TRUE(contains(result.error(), "cut.pt")) << result.error();
  }
  std::mt19937 rng(5);
  int errors = 0;
  for (int trial = 0; trial < 300; ++trial) {
    auto flipped = bytes;
    for (int k = 0; k < 4; ++k) flipped[rng() % flipped.size()] ^= static_cast<uint8_t>(1 + rng() % 255);
    auto result = read_torch_archive_bytes(flipped, "flipped.pt");  // must not crash or throw
    errors += result ? 0 : 1;
  }
  EXPECT_GT(errors, 0);
}

TEST(TorchArchiveTest, FileErrorsNameTheFile) {
  const auto dir = jp::testing::make_temp_dir("jp-archive");
  auto missing = read_torch_archive(dir / "nope.ckpt");
  ASSERT_FALSE(missing);
  EXPECT_TRUE(contains(missing.error(), "nope.ckpt: no such file")) << missing.error();
  { std::ofstream(dir / "empty.ckpt"); }
  auto empty = read_torch_archive(dir / "empty.ckpt");
  ASSERT_FALSE(empty);
  EXPECT_TRUE(contains(empty.error(), "empty.ckpt")) << empty.error();
  {
    std::ofstream text(dir / "text.ckpt");
    text << "this is not a zip archive at all, just some text that is long enough";
  }
  auto text = read_torch_archive(dir / "text.ckpt");
  ASSERT_FALSE(text);
  EXPECT_TRUE(contains(text.error(), "text.ckpt: not a zip archive")) << text.error();
  auto not_ckpt = read_reference_checkpoint(dir / "missing.ckpt");
  EXPECT_FALSE(not_ckpt);
}

// An archive whose data.pkl is `pickle_bytes`, written as torch.save lays it out.
std::vector<uint8_t> archive_of(const std::string& pickle_bytes) {
  const std::span<const uint8_t> pkl(reinterpret_cast<const uint8_t*>(pickle_bytes.data()),
                                     pickle_bytes.size());
  return write_zip("archive", {{"data.pkl", pkl}});
}

// Checkpoints are untrusted input: a pickle that calls os.system through GLOBAL + REDUCE (what
// a malicious torch.save file does) is refused when the GLOBAL is read, naming the file and the
// global, and nothing runs: the command would create a file.
TEST(UntrustedCheckpointTest, GlobalsOutsideTheAllowListAreRefusedAndNothingRuns) {
  const auto dir = jp::testing::make_temp_dir("jp-evil-ckpt");
  const auto marker = dir / "pwned";
  const std::string command = "touch " + marker.string();
  std::string call = "cos\nsystem\nX"s;
  for (int i = 0; i < 4; ++i) call += static_cast<char>((command.size() >> (8 * i)) & 0xff);
  call += command + "\x85R";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"os.system", "\x80\x02"s + call + "."},
      // The same call inside a state dict, behind a harmless prefix.
      {"os.system", "\x80\x02}q\x00(X\x01\x00\x00\x00w"s + call + "u."},
      {"builtins.eval", "\x80\x02" "cbuiltins\neval\nX\x04\x00\x00\x00" "1+1\x85R."s},
      {"posix.system", "\x80\x02" "cposix\nsystem\nX\x02\x00\x00\x00ls\x85R."s},
      {"torch.load", "\x80\x02" "ctorch\nload\n)R."s},
  };
  for (const auto& [global, body] : cases) {
    const auto path = dir / "evil.ckpt";
    const auto bytes = archive_of(body);
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    for (const auto& error : {read_torch_archive(path).error(), load_checkpoint(path).error(),
                              read_state_dict_file(path).error(), read_model_weights(path).error()}) {
      EXPECT_TRUE(contains(error, path.string() + ": data.pkl: unsupported global '" + global +
                                      "' (not in the allow-list; loading runs no code)"))
          << error;
    }
  }
  // Opcodes that build or call objects other than through the allow-listed GLOBALs.
  for (const auto& [opcode, body] : std::vector<std::pair<std::string, std::string>>{
           {"0x69", "\x80\x02" "(ios\nsystem\nX\x02\x00\x00\x00ls."s},                 // INST
           {"0x93", "\x80\x02X\x02\x00\x00\x00osX\x06\x00\x00\x00system\x93."s},  // STACK_GLOBAL
           {"0x81", "\x80\x02)\x81."s},                                                    // NEWOBJ
           {"0x6f", "\x80\x02(o."s},                                                       // OBJ
           {"0x82", "\x80\x02\x82\x01."s},                                                 // EXT1
       }) {
    auto result = read_torch_archive_bytes(archive_of(body), "evil.pt");
    ASSERT_FALSE(result) << opcode;
    EXPECT_TRUE(contains(result.error(), "evil.pt: data.pkl: unknown pickle opcode " + opcode))
        << result.error();
  }
  EXPECT_FALSE(std::filesystem::exists(marker));
}

// Inputs the fuzzer (fuzz/fuzz_checkpoint.cpp) or its review found; each must be one error.
TEST(UntrustedCheckpointTest, HostileStructuresAreErrors) {
  // A list appended to itself (DUP, APPEND): a cycle would leak and recurse forever.
  auto cycle = parse(raw_pickle("]2a"));
  ASSERT_FALSE(cycle);
  EXPECT_TRUE(contains(cycle.error(), "holds itself")) << cycle.error();
  // A list put into a tuple, then modified through the memo: a cycle through the tuple.
  auto indirect = parse(raw_pickle("]q\x00h\x00\x85" "0h\x00h\x00\x85" "a"s));
  ASSERT_FALSE(indirect);
  EXPECT_TRUE(contains(indirect.error(), "another container holds")) << indirect.error();
  // Nesting deeper than the limit (the tree's destructor and readers recurse).
  std::string deep;
  for (int i = 0; i < 600; ++i) deep += "]";
  for (int i = 0; i < 599; ++i) deep += "a";
  auto too_deep = parse(raw_pickle(deep));
  ASSERT_FALSE(too_deep);
  EXPECT_TRUE(contains(too_deep.error(), "nesting deeper than 512")) << too_deep.error();
  // A dict freed and a new one at the same address: its key index must not carry over.
  auto reused = parse(raw_pickle("}X\x01\x00\x00\x00kK\x01s0}X\x01\x00\x00\x00kK\x02s"s));
  ASSERT_TRUE(reused) << reused.error();
  ASSERT_EQ((*reused)->entries.size(), 1u);
  EXPECT_EQ((*reused)->find("k")->int_value, 2);
  // Sizes and strides whose extent overflows int64 in the sum over dimensions.
  std::string overflow = "ctorch._utils\n_rebuild_tensor_v2\n((X\x07\x00\x00\x00storage"s +
                         "ctorch\nFloatStorage\nX\x01\x00\x00\x00" "0X\x03\x00\x00\x00" "cpuK\x06tQK\x00"s;
  const std::string big = "\x8a\x08\x00\x00\x00\x00\x00\x00\x00\x20"s;  // 2^61
  overflow += "(K\x05K\x05K\x05K\x05t(" + big + big + big + big + "t\x89" +
              "ccollections\nOrderedDict\n)RtR";
  auto extent = parse(raw_pickle(overflow));
  ASSERT_FALSE(extent);
  EXPECT_TRUE(contains(extent.error(), "overflows")) << extent.error();
}

// Our zip layer against LibTorch's PyTorchStreamReader (the reader torch.load uses) is covered by
// LibTorchReadsWhatWeWrite; records must also be 64-byte aligned as PyTorchStreamWriter writes them.
TEST(TorchArchiveTest, RecordsAreAlignedAndCrcChecked) {
  const auto bytes = torch_archive_bytes(*sample_tree());
  auto zip = ZipReader::open(bytes, "aligned.pt");
  ASSERT_TRUE(zip) << zip.error();
  for (const char* record : {"data.pkl", "data/0", "version"}) {
    auto data = zip->get(record);
    ASSERT_TRUE(data) << data.error();
    EXPECT_EQ((data->data() - bytes.data()) % 64, 0) << record;
  }
  EXPECT_FALSE(zip->has("data/999"));
  auto missing = zip->get("data/999");
  ASSERT_FALSE(missing);
  EXPECT_TRUE(contains(missing.error(), "aligned.pt: record 'data/999' not in the zip index"));
}

// A small model keeps the optimizer test fast.
models::SimplModel small_model(uint64_t seed) {
  torch::manual_seed(seed);
  return models::SimplModel(models::SimplOptions()
                                .d_actor(32)
                                .d_lane(32)
                                .d_rpe(16)
                                .d_embed(32)
                                .n_scene_layer(2)
                                .n_scene_head(4)
                                .num_modes(2)
                                .pred_steps(10)
                                .bezier_order(3));
}

TEST(StateDictTest, MismatchesAreNamedAndNothingIsCopied) {
  auto model = small_model(1);
  auto state = module_state_dict(*model);
  StateDict bad;
  for (size_t idx = 2; idx < state.size(); ++idx) bad.emplace_back(state[idx].first, state[idx].second.clone());
  bad.emplace_back("extra.weight", torch::zeros({2}));
  const std::string mismatch_name = bad[0].first;
  bad[0].second = torch::zeros({3, 5});
  bad[1].second.fill_(9.0);  // a valid entry: must not be copied when the load fails
  const auto before = state[3].second.clone();
  const auto status = load_state_dict(*model, bad, "bad.ckpt");
  ASSERT_FALSE(status);
  const std::string& msg = status.message();
  EXPECT_TRUE(contains(msg, "bad.ckpt: missing keys: " + state[0].first + ", " + state[1].first))
      << msg;
  EXPECT_TRUE(contains(msg, "; unexpected keys: extra.weight")) << msg;
  EXPECT_TRUE(contains(msg, "; shape mismatch: " + mismatch_name + " (file [3, 5], model [")) << msg;
  EXPECT_TRUE(torch::equal(model->named_parameters()[3].value(), before));
  // The intact state loads.
  auto other = small_model(2);
  ASSERT_TRUE(load_state_dict(*other, state, "good"));
  for (size_t idx = 0; idx < state.size(); ++idx) {
    EXPECT_TRUE(torch::equal(other->named_parameters()[idx].value(), state[idx].second));
  }
}

TEST(CheckpointTest, LoadRejectsForeignAndCorruptFiles) {
  const auto dir = jp::testing::make_temp_dir("jp-ckpt-bad");
  auto plain = Value::dict();
  plain->set("w", tensor_value(torch::zeros({2})));
  ASSERT_TRUE(write_torch_archive(dir / "plain.pt", *plain));
  auto foreign = load_checkpoint(dir / "plain.pt");
  ASSERT_FALSE(foreign);
  EXPECT_TRUE(contains(foreign.error(), "not a jointpred checkpoint")) << foreign.error();
  // A state-dict file is still a valid state dict.
  auto sd = read_state_dict_file(dir / "plain.pt");
  ASSERT_TRUE(sd) << sd.error();
  EXPECT_EQ(sd->size(), 1u);

  auto model = small_model(5);
  TrainingCheckpoint ckpt;
  ckpt.model = module_state_dict(*model);
  ASSERT_TRUE(save_checkpoint(dir / "good.ckpt", ckpt));
  std::ifstream in(dir / "good.ckpt", std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (size_t len : {bytes.size() / 2, bytes.size() - 100, bytes.size() - 1}) {
    std::ofstream out(dir / "cut.ckpt", std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(len));
    out.close();
    auto cut = load_checkpoint(dir / "cut.ckpt");
    ASSERT_FALSE(cut) << len;
    EXPECT_TRUE(contains(cut.error(), "cut.ckpt")) << cut.error();
  }
}

}  // namespace
}  // namespace jp::serialize

namespace jp::serialize {
namespace {

TEST(ZipArchive, Crc32IsTheZipChecksum) {
  const std::string check = "123456789";  // the CRC-32 check value of the zip polynomial
  EXPECT_EQ(crc32({reinterpret_cast<const uint8_t*>(check.data()), check.size()}), 0xCBF43926u);
  EXPECT_EQ(crc32({}), 0u);
}

}  // namespace
}  // namespace jp::serialize
