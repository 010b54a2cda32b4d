// ActorNet's channels-last CPU inference kernels against the ATen modules they replace (the
// reference computation), layer by layer and end to end; and the row kernels against ATen ops.
#include "jp/models/simpl/actor_net.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "jp/models/layers/conv1d_block.h"
#include "jp/models/layers/conv1d_kernels.h"
#include "jp/models/layers/res1d.h"
#include "model_test_util.h"

namespace jp::models {
namespace {

using testing::max_abs_diff;

// Perturbs every parameter so that the GroupNorm affines are not the identity.
void perturb(torch::nn::Module& module, uint64_t seed) {
  torch::manual_seed(seed);
  torch::NoGradGuard no_grad;
  for (auto& p : module.parameters()) p.add_(torch::randn_like(p) * 0.3);
}

torch::Tensor channels_last_of(const torch::Tensor& x) { return x.transpose(1, 2).contiguous(); }

TEST(Conv1dKernelsTest, Im2colMatchesUnfoldWithPadding) {
  // Several channel counts, the first layer's 14 among them.
  for (int64_t channels : {5, 8, 14, 32}) {
    for (int64_t stride : {1, 2}) {
      for (int64_t length : {1, 2, 5, 8}) {
        SCOPED_TRACE(std::to_string(channels) + "/" + std::to_string(stride) + "/" +
                     std::to_string(length));
        const int64_t batch = 3;
        auto x = torch::randn({batch, length, channels});
        const int64_t out_length = kernels::conv3_out_length(length, stride);
        auto col = torch::full({batch, out_length, 3 * channels}, 7.f);
        kernels::conv3_im2col(x.data_ptr<float>(), col.data_ptr<float>(), batch, length, channels,
                              stride);
        // [B, C, L + 2] padded; unfold taps of 3 at the stride -> [B, C, L_out, 3].
        auto padded = at::constant_pad_nd(x.transpose(1, 2), {1, 1});
        auto taps = padded.unfold(2, 3, stride);
        auto expected = taps.permute({0, 2, 1, 3}).reshape({batch, out_length, 3 * channels});
        EXPECT_TRUE(torch::equal(col, expected));
      }
    }
  }
}

TEST(Conv1dKernelsTest, GroupNormMatchesTorch) {
  for (int64_t channels : {3, 8, 20, 128}) {
    SCOPED_TRACE(channels);
    const int64_t batch = 4, length = 6;
    auto x = torch::randn({batch, length, channels}) * 3 + 1;
    auto gamma = torch::randn({channels});
    auto beta = torch::randn({channels});
    auto res = torch::randn({batch, length, channels});
    auto expected = at::group_norm(x.transpose(1, 2), 1, gamma, beta, 1e-5).transpose(1, 2);
    auto y = torch::empty_like(x);
    kernels::group_norm1(x.data_ptr<float>(), y.data_ptr<float>(), gamma.data_ptr<float>(),
                         beta.data_ptr<float>(), nullptr, batch, length, channels, 1e-5f, false, 0);
    EXPECT_LT(max_abs_diff(y, expected), 2e-5);
    // Residual, ReLU, in place, only the last step written.
    auto full = (expected + res).relu();
    auto last = torch::empty({batch, channels});
    kernels::group_norm1(x.data_ptr<float>(), last.data_ptr<float>(), gamma.data_ptr<float>(),
                         beta.data_ptr<float>(), res.data_ptr<float>(), batch, length, channels,
                         1e-5f, true, length - 1);
    EXPECT_LT(max_abs_diff(last, full.select(1, length - 1)), 2e-5);
    kernels::group_norm1(x.data_ptr<float>(), x.data_ptr<float>(), gamma.data_ptr<float>(),
                         beta.data_ptr<float>(), res.data_ptr<float>(), batch, length, channels,
                         1e-5f, true, 0);
    EXPECT_LT(max_abs_diff(x, full), 2e-5);
  }
}

TEST(Conv1dKernelsTest, UpsampleAddMatchesInterpolate) {
  for (int64_t length : {1, 2, 3, 6, 24}) {
    SCOPED_TRACE(length);
    const int64_t batch = 2, channels = 11;
    auto x = torch::randn({batch, length, channels});
    auto y = torch::randn({batch, 2 * length, channels});
    auto expected =
        y + at::upsample_linear1d(x.transpose(1, 2), {2 * length}, false).transpose(1, 2);
    kernels::add_upsampled2(x.data_ptr<float>(), y.data_ptr<float>(), batch, length, channels);
    EXPECT_LT(max_abs_diff(y, expected), 1e-6);
  }
}

TEST(ActorNetKernelsTest, Res1dAndConvBlockMatchAten) {
  torch::NoGradGuard no_grad;
  // Identity and downsampling shortcuts, odd and even lengths at stride 2.
  for (auto [cin, cout, stride] : std::vector<std::tuple<int64_t, int64_t, int64_t>>{
           {16, 16, 1}, {14, 32, 1}, {32, 64, 2}, {8, 8, 2}}) {
    Res1d block(Res1dOptions(cin, cout).stride(stride));
    Conv1dBlock lateral(Conv1dBlockOptions(cin, cout).stride(stride).activation(true));
    perturb(*block, 1);
    perturb(*lateral, 2);
    // The kernels need packed weights: none before prepare_inference, none after train().
    EXPECT_FALSE(block->channels_last_applicable());
    prepare_inference(*block);
    prepare_inference(*lateral);
    ASSERT_TRUE(block->channels_last_applicable());
    ASSERT_TRUE(lateral->channels_last_applicable());
    for (int64_t length : {1, 7, 12}) {
      SCOPED_TRACE(std::to_string(cin) + "->" + std::to_string(cout) + " s" +
                   std::to_string(stride) + " L" + std::to_string(length));
      auto x = torch::randn({5, cin, length});
      auto expected = block(x);
      auto ours = block->forward_channels_last(channels_last_of(x));
      EXPECT_LT(max_abs_diff(ours, channels_last_of(expected)), 2e-5);
      auto last = block->forward_channels_last(channels_last_of(x), /*last_step_only=*/true);
      EXPECT_LT(max_abs_diff(last, expected.select(2, expected.size(2) - 1)), 2e-5);
      EXPECT_LT(max_abs_diff(lateral->forward_channels_last(channels_last_of(x)),
                             channels_last_of(lateral(x))),
                2e-5);
    }
  }
}

TEST(ActorNetKernelsTest, KernelsEqualAtenPath) {
  for (auto [channels, hidden, scales, length] :
       std::vector<std::tuple<int64_t, int64_t, int64_t, int64_t>>{
           {14, 128, 4, 48}, {14, 128, 4, 8}, {6, 32, 3, 60}, {3, 24, 1, 5}}) {
    ActorNet net(ActorNetOptions().in_channels(channels).hidden_size(hidden).n_fpn_scale(scales));
    perturb(*net, 3);
    prepare_inference(*net);
    for (int64_t batch : {1, 3, 17}) {
      SCOPED_TRACE(std::to_string(channels) + "/" + std::to_string(hidden) + "/" +
                   std::to_string(scales) + " L" + std::to_string(length) + " B" +
                   std::to_string(batch));
      torch::NoGradGuard no_grad;
      auto x = torch::randn({batch, channels, length});
      const auto input = x.clone();
      ASSERT_TRUE(net->kernels_applicable(x));
      net->set_inference_kernels(false);
      auto expected = net(x);
      net->set_inference_kernels(true);
      auto ours = net(x);
      ASSERT_EQ(ours.sizes(), expected.sizes());
      EXPECT_LT(max_abs_diff(ours, expected), 1e-5 * (1 + expected.abs().max().item<double>()));
      EXPECT_TRUE(torch::equal(x, input));
      // Not trivially equal: the output depends on the input.
      EXPECT_GT(max_abs_diff(net(torch::randn_like(x)), expected), 1e-3);
    }
  }
}

TEST(ActorNetKernelsTest, ThreadCountDoesNotChangeTheResult) {
  ActorNet net(ActorNetOptions{});
  perturb(*net, 4);
  torch::NoGradGuard no_grad;
  auto x = torch::randn({13, 14, 48});
  const int before = at::get_num_threads();
  at::set_num_threads(1);
  auto one = net(x);
  at::set_num_threads(2);
  auto two = net(x);
  at::set_num_threads(before);
  EXPECT_LT(max_abs_diff(one, two), 1e-5);
}

TEST(ActorNetKernelsTest, GradientsUseTheAtenPath) {
  ActorNet net(ActorNetOptions{});
  perturb(*net, 5);
  auto x = torch::randn({4, 14, 48});
  // Parameters require grad and grad mode is on: the kernels do not apply, autograd works.
  EXPECT_FALSE(net->kernels_applicable(x));
  auto out = net(x);
  ASSERT_TRUE(out.requires_grad());
  out.square().sum().backward();
  const auto& weight = net->named_parameters()["groups.0.0.conv1.weight"];
  ASSERT_TRUE(weight.grad().defined());
  EXPECT_GT(weight.grad().abs().sum().item<double>(), 0.0);
  {
    torch::NoGradGuard no_grad;
    EXPECT_FALSE(net->kernels_applicable(x));  // not prepared
    prepare_inference(*net);
    EXPECT_TRUE(net->kernels_applicable(x));
    EXPECT_LT(max_abs_diff(net(x), out.detach()), 1e-5 * (1 + out.abs().max().item<double>()));
    net->train();  // drops the packs
    EXPECT_FALSE(net->kernels_applicable(x));
  }
  // Off the kernels' domain: float64 runs the ATen modules.
  torch::NoGradGuard no_grad;
  net->to(torch::kFloat64);
  EXPECT_FALSE(net->kernels_applicable(x.to(torch::kFloat64)));
  EXPECT_EQ(net(x.to(torch::kFloat64)).scalar_type(), torch::kFloat64);
}

}  // namespace
}  // namespace jp::models
