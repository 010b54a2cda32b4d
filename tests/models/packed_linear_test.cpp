// packed_linear and PackedLinear: the packed GEMM path against at::linear, the fallbacks (autograd,
// unsupported shapes), and the per-thread packed-weight cache: it must notice in-place changes,
// freed and reallocated weights, column slices of one storage, and inference tensors.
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

TEST(PackedLinearTest, MatchesLinearForShapesLayoutsAndBias) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(0);
  for (int64_t n : {16, 32, 48, 128, 256}) {
    for (int64_t k : {3, 42, 128, 300}) {
      auto w = torch::randn({n, k});
      auto b = torch::randn({n});
      auto x = torch::randn({5, 7, k});
      ASSERT_TRUE(packed_linear_applies(x, w, b));
      EXPECT_LT(max_abs_diff(packed_linear(x, w, b), reference(x, w, b)), 1e-4);
      EXPECT_LT(max_abs_diff(packed_linear(x, w), reference(x, w, {})), 1e-4);
      // A non-contiguous input (every other row).
      auto xs = torch::randn({40, k}).slice(0, 0, 40, 2);
      EXPECT_LT(max_abs_diff(packed_linear(xs, w, b), reference(xs, w, b)), 1e-4);
    }
  }
  // Empty input keeps its shape.
  auto w = torch::randn({16, 8});
  EXPECT_EQ(packed_linear(torch::randn({0, 8}), w).sizes(), (std::vector<int64_t>{0, 16}));
}

TEST(PackedLinearTest, FallsBackWhereTheKernelDoesNotApply) {
  torch::manual_seed(1);
  auto x = torch::randn({4, 8});
  // Output widths the panels cannot hold, a transposed weight, doubles.
  auto w1 = torch::randn({1, 8});
  EXPECT_FALSE(packed_linear_applies(x, w1));
  EXPECT_LT(max_abs_diff(packed_linear(x, w1), at::linear(x, w1)), 1e-6);
  auto wt = torch::randn({8, 16}).t();
  EXPECT_FALSE(packed_linear_applies(x, wt));
  EXPECT_FALSE(packed_linear_applies(x.to(torch::kDouble), torch::randn({16, 8}, torch::kDouble)));
  // Autograd: the result has a graph and the gradients of at::linear.
  auto w = torch::randn({16, 8}, torch::requires_grad());
  EXPECT_FALSE(packed_linear_applies(x, w));
  auto y = packed_linear(x, w);
  ASSERT_TRUE(y.requires_grad());
  y.sum().backward();
  EXPECT_LT(max_abs_diff(w.grad(), x.sum(0).expand({16, 8})), 1e-5);
  // Under NoGradGuard the same weight takes the kernel.
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(packed_linear_applies(x, w));
}

TEST(PackedLinearTest, CacheSeesInPlaceChangesAndReallocatedWeights) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(2);
  auto x = torch::randn({30, 64});
  auto w = torch::randn({32, 64});
  auto first = packed_linear(x, w);
  EXPECT_LT(max_abs_diff(first, reference(x, w, {})), 1e-4);
  w.add_(1.0);  // bumps the version counter
  EXPECT_LT(max_abs_diff(packed_linear(x, w), reference(x, w, {})), 1e-4);
  w.copy_(torch::randn({32, 64}));
  EXPECT_LT(max_abs_diff(packed_linear(x, w), reference(x, w, {})), 1e-4);
  // Weights freed and reallocated (glibc hands the same block back): each result is its own.
  for (int i = 0; i < 20; ++i) {
    auto wi = torch::randn({32, 64});
    EXPECT_LT(max_abs_diff(packed_linear(x, wi), reference(x, wi, {})), 1e-4) << i;
  }
  // Column and row slices of one storage are different weights.
  auto wide = torch::randn({64, 128});
  for (int64_t off : {0, 64}) {
    auto part = wide.narrow(1, off, 64);
    EXPECT_LT(max_abs_diff(packed_linear(x, part), reference(x, part, {})), 1e-4) << off;
  }
  auto rows = wide.narrow(0, 16, 32).narrow(1, 0, 64);
  EXPECT_LT(max_abs_diff(packed_linear(x, rows), reference(x, rows, {})), 1e-4);
}

TEST(PackedLinearTest, InferenceTensorWeightsAreCheckedByContent) {
  c10::InferenceMode guard;
  torch::manual_seed(3);
  auto x = torch::randn({9, 32});
  auto w = torch::randn({16, 32});
  ASSERT_TRUE(w.is_inference());
  EXPECT_LT(max_abs_diff(packed_linear(x, w), reference(x, w, {})), 1e-4);
  // In place inside InferenceMode: no version counter moves, the content check must see it.
  w.mul_(-2.0);
  EXPECT_LT(max_abs_diff(packed_linear(x, w), reference(x, w, {})), 1e-4);
  w.index_put_({3, 5}, 100.f);
  EXPECT_LT(max_abs_diff(packed_linear(x, w), reference(x, w, {})), 1e-3);
}

TEST(PackedLinearTest, CacheStaysBounded) {
  torch::NoGradGuard no_grad;
  auto x = torch::randn({2, 16});
  auto w0 = torch::randn({16, 16});
  const auto held = packed_weight(w0);  // must survive the cache being emptied below
  const std::vector<float> held_data = held->data;
  std::vector<torch::Tensor> alive;
  for (int i = 0; i < 700; ++i) {
    alive.push_back(torch::randn({16, 16}));
    (void)packed_linear(x, alive.back());
  }
  EXPECT_LE(packed_weight_cache_size(), 512);
  EXPECT_GT(packed_weight_cache_size(), 0);
  EXPECT_EQ(held->data, held_data);
  auto y = torch::empty({2, 16});
  kernels::gemm(x.data_ptr<float>(), 2, *held, y.data_ptr<float>());
  EXPECT_LT(max_abs_diff(y, reference(x, w0, {})), 1e-4);
  // A weight the kernels cannot take is refused by name.
  try {
    (void)packed_weight(torch::randn({16, 16}).t().contiguous().t());
    FAIL() << "a transposed weight was packed";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("unit column stride"), std::string::npos) << e.what();
  }
  // Still correct after the cache was emptied.
  EXPECT_LT(max_abs_diff(packed_linear(x, alive.front()), reference(x, alive.front(), {})), 1e-4);
}

TEST(PackedLinearTest, ThreadsSplitTheRowsWithTheSameResult) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(4);
  auto x = torch::randn({1000, 128});
  auto w = torch::randn({128, 128});
  auto b = torch::randn({128});
  const int before = at::get_num_threads();
  at::set_num_threads(1);
  auto one = packed_linear(x, w, b);
  at::set_num_threads(2);
  auto two = packed_linear(x, w, b);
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
  {
    torch::NoGradGuard no_grad;
    EXPECT_LT(max_abs_diff(seq->forward(x), plain(x)), 1e-5);
  }
  // With autograd: gradients flow to the module's parameters.
  seq->forward(x).sum().backward();
  ASSERT_TRUE(packed->weight.grad().defined());
  EXPECT_LT(max_abs_diff(packed->weight.grad(), x.sum(0).expand({32, 24})), 1e-5);
}

}  // namespace
}  // namespace jp::models
