// The fused SFT's attention kernel (scores, softmax, weighted sums) against ATen's bmm + softmax +
// bmm. Sender counts rise and fall between calls, so the kernel's per-thread weight buffer grows.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "jp/models/layers/sft_kernels.h"
#include "model_test_util.h"

namespace jp::models {
namespace {

using testing::max_abs_diff;
constexpr int64_t kHeads = kernels::kAttentionHeads;

torch::Tensor reference_attention(const torch::Tensor& p, const torch::Tensor& qk) {
  // p [R, S, D], qk [R, H, D] -> [R, H, D]
  return at::bmm(at::bmm(qk, p.transpose(1, 2)).softmax(-1), p);
}

torch::Tensor kernel_attention(const torch::Tensor& p, const torch::Tensor& qk) {
  auto agg = torch::full({p.size(0), kHeads, p.size(2)}, 123.f);
  kernels::attention_rows(p.data_ptr<float>(), qk.data_ptr<float>(), agg.data_ptr<float>(),
                          p.size(0), p.size(1), p.size(2));
  return agg;
}

TEST(SftKernelsTest, AttentionRowsMatchSoftmaxAttention) {
  torch::manual_seed(0);
  for (int64_t dim : {16, 64, 128}) {
    for (int64_t senders : {1, 2, 7, 80, 333}) {
      SCOPED_TRACE(std::to_string(dim) + "/" + std::to_string(senders));
      auto p = torch::randn({3, senders, dim}).relu();  // memory rows are ReLU outputs
      auto qk = torch::randn({3, kHeads, dim}) * 0.5;
      auto expected = reference_attention(p, qk);
      EXPECT_LT(max_abs_diff(kernel_attention(p, qk), expected), 1e-5);
    }
  }
}

TEST(SftKernelsTest, AttentionRowsStableForRisingAndExtremeScores) {
  torch::manual_seed(1);
  const int64_t senders = 50, dim = 128;
  // Scores that rise with the sender (the maximum is the last sender) and spread up to the
  // hundreds (exp underflows for most senders).
  auto dir = torch::randn({dim}).abs();
  auto ramp = torch::linspace(0.1, 5.0, senders).view({1, senders, 1});
  auto noise = torch::rand({1, senders, dim}) * 0.1;
  auto p = ramp * dir.view({1, 1, dim}) + noise;
  auto qk = (dir / dir.norm()).view({1, 1, dim}).expand({1, kHeads, dim}).contiguous() *
            torch::linspace(0.5, 60, kHeads).view({1, kHeads, 1});
  auto expected = reference_attention(p, qk);
  auto ours = kernel_attention(p, qk);
  EXPECT_TRUE(torch::isfinite(ours).all().item<bool>());
  EXPECT_LT(max_abs_diff(ours, expected), 1e-4 * expected.abs().max().item<double>());
  // Reversed order: the first sender holds the maximum.
  auto p_rev = p.flip(1).contiguous();
  EXPECT_LT(max_abs_diff(kernel_attention(p_rev, qk), expected),
            1e-4 * expected.abs().max().item<double>());
}

}  // namespace
}  // namespace jp::models
