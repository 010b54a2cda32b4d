// packed_linear, WeightPacks and PackedLinear: the packed GEMM path against at::linear, the
// fallbacks (autograd, unsupported shapes, no pack), and the module-owned packs: a pack must stop
// being used after in-place changes, for another weight, for another view of one storage, after
// train(), and for inference tensors changed in place.
#include "jp/models/layers/packed_linear.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <string>
#include <vector>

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

}  // namespace
}  // namespace jp::models
