// packed_linear, WeightPacks and PackedLinear: the packed GEMM path against at::linear, the
// fallbacks (autograd, unsupported shapes, no pack), and the module-owned packs: a pack must stop
// being used after in-place changes, for another weight, for another view of one storage, after
// train(), and for inference tensors changed in place. linear_train (the training Linear on the
// packed kernels): outputs and every gradient against at::linear's, where packed_linear takes it,
// and its independence of the thread count. mlp_forward (Linear -> LayerNorm -> ReLU fused at
// inference) against the modules.
#include "jp/models/layers/packed_linear.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "jp/models/layers/mlp.h"
#include "model_test_util.h"

namespace jp::models {
namespace {

using testing::max_abs_diff;

torch::Tensor reference(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  return at::linear(x.to(torch::kDouble), w.to(torch::kDouble),
                    b.defined() ? b.to(torch::kDouble) : torch::Tensor())
      .to(torch::kFloat);
}

// x W^T + b through a pack made for this call.
torch::Tensor packed_once(const torch::Tensor& x, const torch::Tensor& w,
                          const torch::Tensor& b = {}) {
  WeightPacks packs;
  packs.pack(w, kernels::best_isa());
  EXPECT_NE(packs.find(w), nullptr);
  return packed_linear(x, w, b, packs.find(w));
}

TEST(PackedLinearTest, MatchesLinearForShapesLayoutsAndBias) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(0);
  for (int64_t n : {16, 32, 48, 128, 256}) {
    for (int64_t k : {3, 42, 128, 300}) {
      auto w = torch::randn({n, k});
      auto b = torch::randn({n});
      auto x = torch::randn({5, 7, k});
      ASSERT_TRUE(packed_linear_applies(x, w, b));
      EXPECT_LT(max_abs_diff(packed_once(x, w, b), reference(x, w, b)), 1e-4);
      EXPECT_LT(max_abs_diff(packed_once(x, w), reference(x, w, {})), 1e-4);
      // A non-contiguous input (every other row).
      auto xs = torch::randn({40, k}).slice(0, 0, 40, 2);
      EXPECT_LT(max_abs_diff(packed_once(xs, w, b), reference(xs, w, b)), 1e-4);
    }
  }
  // Empty input keeps its shape.
  auto w = torch::randn({16, 8});
  EXPECT_EQ(packed_once(torch::randn({0, 8}), w).sizes(), (std::vector<int64_t>{0, 16}));
  // Every ISA this CPU has gives the same result.
  auto x = torch::randn({33, 128});
  auto w2 = torch::randn({64, 128});
  for (auto isa :
       {kernels::KernelIsa::kGeneric, kernels::KernelIsa::kAvx2, kernels::KernelIsa::kAvx512}) {
    if (!kernels::isa_supported(isa)) {
      WeightPacks packs;
      EXPECT_THROW(packs.pack(w2, isa), std::exception);
      continue;
    }
    WeightPacks packs;
    packs.pack(w2, isa);
    ASSERT_NE(packs.find(w2), nullptr);
    EXPECT_EQ(packs.find(w2)->isa, isa);
    EXPECT_LT(max_abs_diff(packed_linear(x, w2, {}, packs.find(w2)), reference(x, w2, {})), 1e-4)
        << kernels::isa_name(isa);
  }
}

TEST(PackedLinearTest, FallsBackWhereTheKernelDoesNotApply) {
  torch::manual_seed(1);
  auto x = torch::randn({4, 8});
  // Output widths the panels cannot hold, a transposed weight, doubles: nothing is packed.
  WeightPacks packs;
  auto w1 = torch::randn({1, 8});
  EXPECT_FALSE(packed_linear_applies(x, w1));
  packs.pack(w1, kernels::best_isa());
  EXPECT_EQ(packs.size(), 0);
  EXPECT_LT(max_abs_diff(packed_linear(x, w1, {}, packs.find(w1)), at::linear(x, w1)), 1e-6);
  auto wt = torch::randn({8, 16}).t();
  EXPECT_FALSE(packed_linear_applies(x, wt));
  packs.pack(wt, kernels::best_isa());
  EXPECT_EQ(packs.find(wt), nullptr);
  auto wd = torch::randn({16, 8}, torch::kDouble);
  EXPECT_FALSE(packed_linear_applies(x.to(torch::kDouble), wd));
  packs.pack(wd, kernels::best_isa());
  EXPECT_EQ(packs.size(), 0);
  // Autograd: the result has a graph and the gradients of at::linear, pack or not.
  auto w = torch::randn({16, 8}, torch::requires_grad());
  {
    torch::NoGradGuard no_grad;
    packs.pack(w, kernels::best_isa());
  }
  ASSERT_NE(packs.find(w), nullptr);
  EXPECT_FALSE(packed_linear_applies(x, w));
  auto y = packed_linear(x, w, {}, packs.find(w));
  ASSERT_TRUE(y.requires_grad());
  y.sum().backward();
  EXPECT_LT(max_abs_diff(w.grad(), x.sum(0).expand({16, 8})), 1e-5);
  // Under NoGradGuard the same weight takes the kernel.
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(packed_linear_applies(x, w));
  // No pack: at::linear.
  EXPECT_LT(max_abs_diff(packed_linear(x, w, {}, nullptr), at::linear(x, w)), 1e-6);
}

TEST(PackedLinearTest, PacksAreDroppedWhenTheirWeightChanges) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(2);
  auto x = torch::randn({30, 64});
  auto w = torch::randn({32, 64});
  WeightPacks packs;
  packs.pack(w, kernels::best_isa());
  ASSERT_NE(packs.find(w), nullptr);
  EXPECT_LT(max_abs_diff(packed_linear(x, w, {}, packs.find(w)), reference(x, w, {})), 1e-4);
  // In-place changes bump the version counter: the pack is no longer found, the result stays
  // right (ATen), and packing again restores it.
  w.add_(1.0);
  EXPECT_EQ(packs.find(w), nullptr);
  EXPECT_LT(max_abs_diff(packed_linear(x, w, {}, packs.find(w)), reference(x, w, {})), 1e-4);
  packs.pack(w, kernels::best_isa());
  EXPECT_EQ(packs.size(), 1);  // the same view is replaced, not added
  ASSERT_NE(packs.find(w), nullptr);
  EXPECT_LT(max_abs_diff(packed_linear(x, w, {}, packs.find(w)), reference(x, w, {})), 1e-4);
  w.copy_(torch::randn({32, 64}));
  EXPECT_EQ(packs.find(w), nullptr);
  // Another weight of the same shape, even one allocated where a freed one was, is not found:
  // the pack holds its weight's storage.
  for (int i = 0; i < 20; ++i) {
    auto wi = torch::randn({32, 64});
    EXPECT_EQ(packs.find(wi), nullptr) << i;
  }
  // Column and row blocks of one storage are different weights.
  auto wide = torch::randn({64, 128});
  const auto left = wide.narrow(1, 0, 64), right = wide.narrow(1, 64, 64);
  const auto rows = wide.narrow(0, 16, 32).narrow(1, 0, 64);
  WeightPacks blocks;
  blocks.pack(left, kernels::best_isa());
  blocks.pack(rows, kernels::best_isa());
  EXPECT_EQ(blocks.size(), 2);
  EXPECT_EQ(blocks.find(right), nullptr);
  ASSERT_NE(blocks.find(left), nullptr);
  ASSERT_NE(blocks.find(rows), nullptr);
  EXPECT_NE(blocks.find(left), blocks.find(rows));
  EXPECT_LT(max_abs_diff(packed_linear(x, left, {}, blocks.find(left)), reference(x, left, {})),
            1e-4);
  EXPECT_LT(max_abs_diff(packed_linear(x, rows, {}, blocks.find(rows)), reference(x, rows, {})),
            1e-4);
  // A change anywhere in the storage bumps the shared version counter of every view.
  right.zero_();
  EXPECT_EQ(blocks.find(left), nullptr);
  blocks.clear();
  EXPECT_EQ(blocks.size(), 0);
}

TEST(PackedLinearTest, InferenceTensorWeightsAreCheckedByContent) {
  c10::InferenceMode guard;
  torch::manual_seed(3);
  auto x = torch::randn({9, 32});
  auto w = torch::randn({16, 32});
  ASSERT_TRUE(w.is_inference());
  WeightPacks packs;
  packs.pack(w, kernels::best_isa());
  ASSERT_NE(packs.find(w), nullptr);
  EXPECT_LT(max_abs_diff(packed_linear(x, w, {}, packs.find(w)), reference(x, w, {})), 1e-4);
  // In place inside InferenceMode: no version counter moves, the content check must see it.
  w.mul_(-2.0);
  EXPECT_EQ(packs.find(w), nullptr);
  EXPECT_LT(max_abs_diff(packed_linear(x, w, {}, packs.find(w)), reference(x, w, {})), 1e-4);
  packs.pack(w, kernels::best_isa());
  ASSERT_NE(packs.find(w), nullptr);
  w.index_put_({3, 5}, 100.f);
  EXPECT_EQ(packs.find(w), nullptr);
}

TEST(PackedLinearTest, ModulesPackOnPrepareAndDropOnTrainAndOnChange) {
  torch::manual_seed(6);
  torch::nn::Sequential seq(PackedLinear(32, 48), torch::nn::ReLU(), PackedLinear(48, 16));
  auto* first = seq[0]->as<PackedLinearImpl>();
  EXPECT_EQ(inference_pack_count(*seq), 0);
  EXPECT_EQ(first->packed(), nullptr);
  prepare_inference(*seq);
  EXPECT_FALSE(seq->is_training());
  EXPECT_EQ(inference_pack_count(*seq), 2);
  ASSERT_NE(first->packed(), nullptr);
  const auto x = torch::randn({7, 32});
  torch::Tensor packed_out;
  {
    torch::NoGradGuard no_grad;
    packed_out = seq->forward(x);
  }
  // eval() keeps the packs, train() drops them (in every child).
  seq->eval();
  EXPECT_EQ(inference_pack_count(*seq), 2);
  seq->train();
  EXPECT_EQ(inference_pack_count(*seq), 0);
  seq->eval();
  {
    torch::NoGradGuard no_grad;
    EXPECT_LT(max_abs_diff(seq->forward(x), packed_out), 1e-5);  // ATen, same maths
  }
  prepare_inference(*seq);
  {
    torch::NoGradGuard no_grad;
    first->weight.mul_(0.5);  // a parameter change: that pack stops being used
  }
  EXPECT_EQ(first->packed(), nullptr);
  EXPECT_NE(seq[2]->as<PackedLinearImpl>()->packed(), nullptr);
  drop_inference(*seq);
  EXPECT_EQ(inference_pack_count(*seq), 0);
  EXPECT_THROW(prepare_inference(*seq, static_cast<kernels::KernelIsa>(99)), std::exception);
}

TEST(PackedLinearTest, ThreadsSplitTheRowsWithTheSameResult) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(4);
  auto x = torch::randn({1000, 128});
  auto w = torch::randn({128, 128});
  auto b = torch::randn({128});
  WeightPacks packs;
  packs.pack(w, kernels::best_isa());
  ASSERT_NE(packs.find(w), nullptr);
  const int before = at::get_num_threads();
  at::set_num_threads(1);
  auto one = packed_linear(x, w, b, packs.find(w));
  at::set_num_threads(2);
  auto two = packed_linear(x, w, b, packs.find(w));
  at::set_num_threads(before);
  EXPECT_TRUE(torch::equal(one, two));
}

// Relative difference |a - b| / |b| (Frobenius norms).
double rel_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a.to(torch::kDouble) - b.to(torch::kDouble)).norm().item<double>() /
         std::max(b.to(torch::kDouble).norm().item<double>(), 1e-30);
}

// The name of y's autograd node.
std::string node_name(const torch::Tensor& y) {
  return y.grad_fn() != nullptr ? y.grad_fn()->name() : std::string("none");
}

// Whether y comes from linear_train's autograd function (directly, or through the view that
// restores the input's leading dimensions).
bool from_linear_train(const torch::Tensor& y) {
  auto node = y.grad_fn();
  if (node != nullptr && node->name() == "ViewBackward0" && node->num_outputs() > 0) {
    node = node->next_edge(0).function;
  }
  return node != nullptr && node->name().find("LinearTrainFunction") != std::string::npos;
}

TEST(PackedLinearTest, TrainingPathGivesTheGradientsOfLinear) {
  torch::manual_seed(6);
  struct Case {
    std::vector<int64_t> x_sizes;
    int64_t n;
    bool bias, transposed_input;
  };
  // K % 16 == 0 runs every product on the packed kernels; other K take at::mm in the backward.
  const std::vector<Case> cases = {{{1, 128}, 128, true, false},    {{37, 64}, 16, true, false},
                                   {{5, 7, 128}, 256, true, false}, {{300, 256}, 128, false, false},
                                   {{9, 48}, 720, true, true},      {{50, 100}, 48, true, false},
                                   {{3, 4, 5}, 32, false, false}};
  for (const auto& c : cases) {
    const int64_t k = c.x_sizes.back();
    auto x0 = torch::randn(c.x_sizes);
    if (c.transposed_input) x0 = torch::randn({k, c.x_sizes[0]}).t();  // non-contiguous
    auto w0 = torch::randn({c.n, k}) / std::sqrt(static_cast<double>(k));
    auto b0 = torch::randn({c.n});
    auto dy = torch::randn(at::linear(x0, w0).sizes());
    auto run = [&](bool ours) {
      auto x = x0.clone().requires_grad_(true);
      auto w = w0.clone().requires_grad_(true);
      auto b = b0.clone().requires_grad_(true);
      const torch::Tensor bias = c.bias ? b : torch::Tensor();
      EXPECT_TRUE(linear_train_applies(x, w, bias));
      auto y = ours ? linear_train(x, w, bias) : at::linear(x, w, bias);
      if (ours) {
        EXPECT_TRUE(from_linear_train(y)) << node_name(y);
      }
      (y * dy).sum().backward();
      return std::vector<torch::Tensor>{y.detach(), x.grad(), w.grad(),
                                        c.bias ? b.grad() : torch::zeros({1})};
    };
    const auto ours = run(true);
    const auto aten = run(false);
    const char* what[] = {"y", "d_x", "d_W", "d_b"};
    for (size_t i = 0; i < ours.size(); ++i) {
      ASSERT_EQ(ours[i].sizes(), aten[i].sizes()) << what[i];
      EXPECT_LT(rel_diff(ours[i], aten[i]), 1e-5)
          << what[i] << " for x " << x0.sizes() << ", N " << c.n;
    }
  }
}

TEST(PackedLinearTest, TrainingPathOnlyWhereItApplies) {
  torch::manual_seed(7);
  auto x = torch::randn({10, 32});
  auto w = torch::randn({64, 32}, torch::requires_grad());
  // Autograd needed: the training function; no gradient needed or under NoGradGuard: not.
  EXPECT_TRUE(linear_train_applies(x, w));
  EXPECT_FALSE(linear_train_applies(x, w.detach()));
  {
    torch::NoGradGuard no_grad;
    EXPECT_FALSE(linear_train_applies(x, w));
  }
  // Widths the kernel cannot take (N % 16 != 0), double, a weight without unit column stride:
  // ATen, with its gradients.
  auto narrow = torch::randn({10, 32}, torch::requires_grad());
  EXPECT_FALSE(linear_train_applies(x, narrow));
  auto y = packed_linear(x, narrow, {}, nullptr);
  EXPECT_NE(node_name(y).find("Mm"), std::string::npos) << node_name(y);
  EXPECT_FALSE(
      linear_train_applies(x.to(torch::kDouble), w.detach().to(torch::kDouble).requires_grad_()));
  auto wt = torch::randn({32, 64}).t().requires_grad_();
  EXPECT_FALSE(linear_train_applies(x, wt));
  // Only the input requires grad: d_x alone, and it equals ATen's.
  auto xg = x.clone().requires_grad_(true);
  auto wd = w.detach();
  ASSERT_TRUE(linear_train_applies(xg, wd));
  packed_linear(xg, wd, {}, nullptr).sum().backward();
  EXPECT_LT(rel_diff(xg.grad(), torch::ones({10, 64}).mm(wd)), 1e-5);
  // packed_linear takes it from kTrainMinRows rows on, ATen below.
  EXPECT_TRUE(from_linear_train(packed_linear(torch::randn({kTrainMinRows, 32}), w, {}, nullptr)));
  EXPECT_TRUE(
      from_linear_train(packed_linear(torch::randn({2, kTrainMinRows / 2, 32}), w, {}, nullptr)));
  EXPECT_FALSE(
      from_linear_train(packed_linear(torch::randn({kTrainMinRows - 1, 32}), w, {}, nullptr)));
  // An empty input keeps its shape.
  EXPECT_EQ(packed_linear(torch::randn({0, 32}), w, {}, nullptr).sizes(),
            (std::vector<int64_t>{0, 64}));
  EXPECT_EQ(linear_train(torch::randn({0, 32}), w, {}).sizes(), (std::vector<int64_t>{0, 64}));
}

TEST(PackedLinearTest, TrainingPathIsTheSameAtOneAndTwoThreads) {
  torch::manual_seed(8);
  auto x0 = torch::randn({1000, 128});
  auto w0 = torch::randn({128, 128});
  auto b0 = torch::randn({128});
  auto run = [&](int threads) {
    const int before = at::get_num_threads();
    at::set_num_threads(threads);
    auto x = x0.clone().requires_grad_(true);
    auto w = w0.clone().requires_grad_(true);
    auto b = b0.clone().requires_grad_(true);
    auto y = packed_linear(x, w, b, nullptr);
    (y * y).sum().backward();
    at::set_num_threads(before);
    return std::vector<torch::Tensor>{y.detach(), x.grad(), w.grad(), b.grad()};
  };
  const auto one = run(1);
  const auto two = run(2);
  for (size_t i = 0; i < one.size(); ++i) EXPECT_TRUE(torch::equal(one[i], two[i])) << i;
}

TEST(PackedLinearTest, ModuleKeepsTheLinearNamesAndMatchesIt) {
  torch::manual_seed(5);
  PackedLinear packed(24, 32);
  torch::manual_seed(5);
  torch::nn::Linear plain(24, 32);
  // Same initialisation (same RNG draws), same parameter names.
  EXPECT_TRUE(torch::equal(packed->weight, plain->weight));
  EXPECT_TRUE(torch::equal(packed->bias, plain->bias));
  std::vector<std::string> names;
  for (const auto& p : packed->named_parameters()) names.push_back(p.key());
  EXPECT_EQ(names, (std::vector<std::string>{"weight", "bias"}));
  torch::nn::Sequential seq(packed);
  EXPECT_NE(seq[0]->as<torch::nn::Linear>(), nullptr);
  auto x = torch::randn({6, 24});
  prepare_inference(*seq);
  ASSERT_NE(packed->packed(), nullptr);
  {
    torch::NoGradGuard no_grad;
    EXPECT_LT(max_abs_diff(seq->forward(x), plain(x)), 1e-5);
  }
  seq->train();
  // With autograd: gradients flow to the module's parameters.
  seq->forward(x).sum().backward();
  ASSERT_TRUE(packed->weight.grad().defined());
  EXPECT_LT(max_abs_diff(packed->weight.grad(), x.sum(0).expand({32, 24})), 1e-5);
}

// mlp_forward: make_mlp's Linear -> LayerNorm -> ReLU runs fused at inference (packed GEMM, then
// the norm and ReLU per row block) with the numbers of the modules' own forward, for every ISA,
// 3-D and empty inputs, a block count that is not a multiple of the row block, a trailing plain
// Linear and a start module; under autograd it is the modules' forward with their gradients.
TEST(PackedLinearTest, MlpForwardFusesLinearNormReluAtInference) {
  for (auto isa :
       {kernels::KernelIsa::kGeneric, kernels::KernelIsa::kAvx2, kernels::KernelIsa::kAvx512}) {
    if (!kernels::isa_supported(isa)) continue;
    SCOPED_TRACE(kernels::isa_name(isa));
    torch::manual_seed(11);
    auto mlp = make_mlp({24, 32, 48}, 16);
    // Non-trivial norm parameters, so that a missing gamma, beta or ReLU shows.
    for (auto& p : mlp->named_parameters()) {
      if (p.key().find("1.") == 0 || p.key().find("4.") == 0) p.value().data().normal_(0.5, 0.5);
    }
    mlp->eval();
    torch::NoGradGuard no_grad;
    for (const auto& x :
         {torch::randn({5, 7, 24}), torch::randn({77, 24}), torch::randn({0, 24})}) {
      const auto modules = mlp->forward(x);  // before any pack: ATen's modules
      prepare_inference(*mlp, isa);
      const auto fused = mlp_forward(mlp, x);
      EXPECT_EQ(fused.sizes(), modules.sizes());
      if (x.numel() > 0) {
        EXPECT_LT(max_abs_diff(fused, modules), 1e-5);
        EXPECT_GT(modules.abs().max().item<double>(), 0.1);
      }
      // From the fourth module on: the second Linear -> LN -> ReLU and the trailing Linear.
      const auto h = mlp->ptr(2)->as<torch::nn::ReLU>()->forward(
          mlp->ptr(1)->as<torch::nn::LayerNorm>()->forward(
              mlp->ptr(0)->as<PackedLinear>()->forward(x)));
      EXPECT_LT(max_abs_diff(mlp_forward(mlp, h, 3), fused), 1e-5);
      mlp->train();  // drops the packs
      mlp->eval();
    }
  }
  // Under autograd: the modules' forward, gradients included.
  torch::manual_seed(12);
  auto mlp = make_mlp({16, 32}, 8);
  prepare_inference(*mlp, kernels::best_isa());
  auto x = torch::randn({40, 16}, torch::requires_grad());
  const auto y = mlp_forward(mlp, x);
  ASSERT_TRUE(y.requires_grad());
  y.square().sum().backward();
  const auto gx = x.grad().clone();
  x.grad().zero_();
  mlp->forward(x).square().sum().backward();
  EXPECT_LT(max_abs_diff(gx, x.grad()), 1e-6);
}

}  // namespace
}  // namespace jp::models
