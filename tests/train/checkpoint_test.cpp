// Unit tests of the torch.save reader/writer and the checkpoint API (no shared data needed).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>
#include <random>

#include "jp/models/model_factory.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/train/checkpoint.h"
#include "jp/train/checkpoint_archive.h"
#include "jp/train/warm_start.h"
#include "support/shared_dir.h"

namespace jp::train {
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
    case Kind::kTensor:
      return a.tensor.scalar_type() == b.tensor.scalar_type() &&
             a.tensor.sizes() == b.tensor.sizes() && torch::equal(a.tensor, b.tensor);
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
  ordered->set("b", Value::from_tensor(torch::arange(6, torch::kFloat32).view({2, 3})));
  ordered->set("a", Value::from_tensor(torch::tensor(3.5, torch::kFloat64)));  // 0-d
  root->set("ordered", ordered);
  auto by_int = Value::dict();
  by_int->entries.emplace_back(Value::integer(7), Value::string("seven"));
  by_int->entries.emplace_back(Value::integer(-3), Value::list({Value::none()}));
  root->set("by_int", by_int);
  auto tensors = Value::list({});
  tensors->items.push_back(Value::from_tensor(torch::randn({3, 4}).t()));  // non-contiguous
  tensors->items.push_back(Value::from_tensor(torch::zeros({0, 5})));
  tensors->items.push_back(Value::from_tensor(torch::tensor({1, -2, 3}, torch::kInt64)));
  tensors->items.push_back(Value::from_tensor(torch::tensor({1, 0, 1}, torch::kBool)));
  tensors->items.push_back(Value::from_tensor(torch::tensor({-7, 9}, torch::kInt16)));
  tensors->items.push_back(Value::from_tensor(torch::randn({4}).to(torch::kFloat16)));
  tensors->items.push_back(Value::from_tensor(torch::randn({2, 2}).to(torch::kBFloat16)));
  tensors->items.push_back(Value::from_tensor(torch::tensor({250}, torch::kUInt8)));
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
  auto tensor = Value::from_tensor(w);
  tensor->location = "cuda:0";
  root->set("w", tensor);
  const auto dir = jp::testing::make_temp_dir("jp-cuda-location");
  ASSERT_TRUE(write_torch_archive(dir / "gpu.pt", *root));
  auto back = read_torch_archive(dir / "gpu.pt");
  ASSERT_TRUE(back) << back.error();
  const Value* read = (*back)->find("w");
  ASSERT_NE(read, nullptr);
  EXPECT_EQ(read->location, "cuda:0");
  EXPECT_TRUE(read->tensor.device().is_cpu());
  EXPECT_TRUE(torch::equal(read->tensor, w));
  auto state = read_state_dict_file(dir / "gpu.pt");
  ASSERT_TRUE(state) << state.error();
  EXPECT_TRUE(torch::equal(state->at(0).second, w));
}

TEST(TorchArchiveTest, LibTorchReadsWhatWeWrite) {
  // An independent reader (LibTorch's torch::pickle_load) on our writer's output.
  auto root = Value::dict();
  root->set("w", Value::from_tensor(torch::randn({5, 3})));
  root->set("n", Value::integer(70000));
  root->set("s", Value::string("text"));
  root->set("f", Value::real(0.25));
  const auto bytes = torch_archive_bytes(*root);
  const std::vector<char> chars(bytes.begin(), bytes.end());
  const auto dict = torch::pickle_load(chars).toGenericDict();
  EXPECT_TRUE(torch::equal(dict.at("w").toTensor(), root->find("w")->tensor));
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
  EXPECT_TRUE(torch::equal((*back)->find("a")->tensor, dict.at("a")));
  EXPECT_TRUE(torch::equal((*back)->find("b")->tensor, dict.at("b")));
}

// A pickle by hand: PROTO 2, then `body`, then STOP.
std::vector<uint8_t> raw_pickle(const std::string& body) {
  const std::string text = "\x80\x02"s + body + ".";
  return std::vector<uint8_t>(text.begin(), text.end());
}

Expected<ValuePtr> parse(const std::vector<uint8_t>& bytes) {
  return pickle::unpickle(
      bytes,
      [](const std::string& key, torch::ScalarType dtype, int64_t numel) -> Expected<torch::Tensor> {
        if (key == "missing") return Error{"storage record 'data/missing' is missing"};
        return torch::zeros({numel}, torch::TensorOptions().dtype(dtype));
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
  EXPECT_EQ((*good)->tensor.sizes(), (std::vector<int64_t>{4}));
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

// Partial warm starts of the per-mode decoders from a SIMPL: every head's cls / reg MLPs are
// copies of SIMPL's shared ones, the proj layers and anchors stay fresh, the rest loads by name.
TEST(WarmStartTest, PerModeHeadsStartFromTheSharedDecoder) {
  models::ModelSpec simpl_spec;
  simpl_spec.simpl = models::SimplOptions().d_embed(16).n_scene_layer(1).n_scene_head(2)
                         .num_modes(3).pred_steps(10).bezier_order(3);
  torch::manual_seed(1);
  auto simpl = models::make_model(simpl_spec);
  const StateDict source = module_state_dict(*simpl);
  const auto value = [&](const std::string& name) {
    for (const auto& [n, t] : source) {
      if (n == name) return t;
    }
    ADD_FAILURE() << "no " << name;
    return torch::Tensor();
  };
  for (const auto decoder : {models::DecoderKind::kMultiMlp, models::DecoderKind::kAnchorTransformer}) {
    SCOPED_TRACE(models::to_string(decoder));
    models::ModelSpec spec = simpl_spec;
    spec.decoder = decoder;
    torch::manual_seed(2);
    auto model = models::make_model(spec);
    auto report = apply_warm_start(*model, source, /*partial=*/true, "simpl.ckpt");
    ASSERT_TRUE(report) << report.error();
    const std::string prefix =
        decoder == models::DecoderKind::kMultiMlp ? "pred_net.heads." : "pred_net.multi_mlp.heads.";
    int copies = 0;
    for (const auto& [name, tensor] : module_state_dict(*model)) {
      if (name.rfind(prefix, 0) == 0) {
        const std::string rest = name.substr(name.find('.', prefix.size()) + 1);  // cls.0.weight
        if (rest.rfind("cls.", 0) == 0 || rest.rfind("reg.", 0) == 0) {
          EXPECT_TRUE(torch::equal(tensor, value("pred_net." + rest))) << name;
          ++copies;
        } else {
          EXPECT_EQ(rest.rfind("proj.", 0), 0u) << name;  // fresh
        }
      } else if (name.rfind("pred_net.", 0) != 0) {
        EXPECT_TRUE(torch::equal(tensor, value(name))) << name;  // the encoder, by name
      }
    }
    EXPECT_GT(copies, 0);
    EXPECT_EQ(report->replicated, copies);
    EXPECT_NE(report->summary().find("per-mode heads copied from the shared decoder"),
              std::string::npos) << report->summary();
    // SIMPL's cls / reg were used; its multihead_proj was not.
    for (const auto& ignored : report->ignored) {
      EXPECT_EQ(ignored.find("pred_net.cls."), std::string::npos) << ignored;
      EXPECT_EQ(ignored.find("pred_net.reg."), std::string::npos) << ignored;
    }
  }
}

double train_step(models::SimplModel& model, torch::optim::Adam& adam, uint64_t seed) {
  torch::manual_seed(seed);
  data::SceneBatch batch;
  batch.actors = torch::randn({3, 14, 48});
  batch.lanes = torch::randn({4, 10, 16});
  batch.rpe = {torch::randn({5, 7, 7})};
  batch.num_actors = {3};
  batch.num_lanes = {4};
  adam.zero_grad();
  auto out = model->forward(batch);
  auto loss = out.trajectories.pow(2).mean() + out.probs.max().mean();
  loss.backward();
  adam.step();
  return loss.item<double>();
}

TEST(CheckpointTest, RoundTripRestoresModelOptimizerAndScheduleExactly) {
  auto model = small_model(3);
  model->train();
  torch::optim::Adam adam(model->parameters(),
                          torch::optim::AdamOptions(2e-3).betas({0.8, 0.99}).eps(1e-7));
  train_step(model, adam, 10);
  train_step(model, adam, 11);

  TrainingCheckpoint ckpt;
  ckpt.epoch = 7;
  ckpt.config_text = "model: simpl\nlr: 2e-3\n";
  ckpt.model = module_state_dict(*model);
  ckpt.optimizer = export_adam_state(adam);
  ckpt.lr_schedule = {"polyline", 6, {2e-3}};
  ASSERT_EQ(ckpt.optimizer.state.size(), model->parameters().size());
  EXPECT_EQ(ckpt.optimizer.state.at(0).step, 2);

  const auto dir = jp::testing::make_temp_dir("jp-ckpt");
  const auto path = dir / "epoch7.ckpt";
  ASSERT_TRUE(save_checkpoint(path, ckpt));
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename(), "epoch7.ckpt") << "temporary file left behind";
  }
  auto loaded = load_checkpoint(path);
  ASSERT_TRUE(loaded) << loaded.error();
  EXPECT_EQ(loaded->epoch, 7);
  EXPECT_EQ(loaded->config_text, ckpt.config_text);
  EXPECT_EQ(loaded->lr_schedule.name, "polyline");
  EXPECT_EQ(loaded->lr_schedule.last_epoch, 6);
  EXPECT_EQ(loaded->lr_schedule.last_lr, std::vector<double>{2e-3});
  ASSERT_EQ(loaded->model.size(), ckpt.model.size());
  for (size_t idx = 0; idx < ckpt.model.size(); ++idx) {
    EXPECT_EQ(loaded->model[idx].first, ckpt.model[idx].first);
    EXPECT_TRUE(torch::equal(loaded->model[idx].second, ckpt.model[idx].second));
  }
  ASSERT_EQ(loaded->optimizer.param_groups.size(), 1u);
  EXPECT_EQ(loaded->optimizer.param_groups[0].lr, 2e-3);
  EXPECT_EQ(loaded->optimizer.param_groups[0].beta1, 0.8);
  EXPECT_EQ(loaded->optimizer.param_groups[0].eps, 1e-7);
  for (const auto& [idx, ps] : ckpt.optimizer.state) {
    const auto& back = loaded->optimizer.state.at(idx);
    EXPECT_EQ(back.step, ps.step);
    EXPECT_TRUE(torch::equal(back.exp_avg, ps.exp_avg));
    EXPECT_TRUE(torch::equal(back.exp_avg_sq, ps.exp_avg_sq));
  }

  // Resume: a fresh model + optimizer restored from the file continue bit-identically.
  auto resumed = small_model(99);
  resumed->train();
  torch::optim::Adam resumed_adam(resumed->parameters(), torch::optim::AdamOptions(1.0));
  ASSERT_TRUE(load_state_dict(*resumed, loaded->model, path.string()));
  ASSERT_TRUE(import_adam_state(loaded->optimizer, resumed_adam, path.string()));
  const double loss_a = train_step(model, adam, 12);
  const double loss_b = train_step(resumed, resumed_adam, 12);
  EXPECT_EQ(loss_a, loss_b);
  const auto pa = model->parameters();
  const auto pb = resumed->parameters();
  for (size_t idx = 0; idx < pa.size(); ++idx) EXPECT_TRUE(torch::equal(pa[idx], pb[idx])) << idx;
}

TEST(CheckpointTest, OptimizerStateShapeMismatchIsRejected) {
  auto model = small_model(4);
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(1e-3));
  train_step(model, adam, 1);
  auto state = export_adam_state(adam);
  state.state.at(3).exp_avg = torch::zeros({1, 2, 3});
  torch::optim::Adam other(model->parameters(), torch::optim::AdamOptions(1e-3));
  const auto status = import_adam_state(state, other, "opt.ckpt");
  ASSERT_FALSE(status);
  EXPECT_TRUE(contains(status.message(), "opt.ckpt: state[3].exp_avg is [1, 2, 3]"))
      << status.message();
  state = export_adam_state(adam);
  state.param_groups[0].params.pop_back();
  EXPECT_FALSE(import_adam_state(state, other, "opt.ckpt"));
}

TEST(CheckpointTest, LoadRejectsForeignAndCorruptFiles) {
  const auto dir = jp::testing::make_temp_dir("jp-ckpt-bad");
  auto plain = Value::dict();
  plain->set("w", Value::from_tensor(torch::zeros({2})));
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
}  // namespace jp::train
