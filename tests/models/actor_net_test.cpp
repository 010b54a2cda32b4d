// ActorNet's channels-last CPU inference and training kernels against the ATen modules they
// replace (the reference computation), layer by layer and end to end, outputs and gradients; and
// the row kernels against ATen ops.
#include "jp/models/simpl/actor_net.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "jp/models/layers/conv1d_block.h"
#include "jp/models/layers/conv1d_kernels.h"
#include "jp/models/layers/conv1d_train.h"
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

TEST(Conv1dKernelsTest, Col2imIsTheAdjointOfIm2col) {
  // <im2col(x), c> = <x, col2im(c)> for every x and c: col2im is the transpose of im2col.
  for (int64_t channels : {5, 14, 32}) {
    for (int64_t stride : {1, 2}) {
      for (int64_t length : {1, 2, 5, 8}) {
        SCOPED_TRACE(std::to_string(channels) + "/" + std::to_string(stride) + "/" +
                     std::to_string(length));
        const int64_t batch = 3;
        const int64_t out_length = kernels::conv3_out_length(length, stride);
        auto x = torch::randn({batch, length, channels}, torch::kFloat64).to(torch::kFloat);
        auto c = torch::randn({batch, out_length, 3 * channels});
        auto col = torch::empty({batch, out_length, 3 * channels});
        kernels::conv3_im2col(x.data_ptr<float>(), col.data_ptr<float>(), batch, length, channels,
                              stride);
        auto dx = torch::full({batch, length, channels}, 7.f);  // overwritten, not added to
        kernels::conv3_col2im(c.data_ptr<float>(), dx.data_ptr<float>(), batch, length, channels,
                              stride);
        const double lhs = (col.to(torch::kFloat64) * c.to(torch::kFloat64)).sum().item<double>();
        const double rhs = (x.to(torch::kFloat64) * dx.to(torch::kFloat64)).sum().item<double>();
        EXPECT_NEAR(lhs, rhs, 1e-4 * (1 + std::abs(lhs)));
        // And against autograd's transpose of the unfold.
        auto xv = x.clone().requires_grad_(true);
        auto taps = at::constant_pad_nd(xv.transpose(1, 2), {1, 1}).unfold(2, 3, stride);
        taps.permute({0, 2, 1, 3}).reshape({batch, out_length, 3 * channels}).backward(c);
        EXPECT_LT(max_abs_diff(dx, xv.grad()), 1e-5);
      }
    }
  }
}

TEST(Conv1dKernelsTest, GroupNormBackwardMatchesAutograd) {
  for (int64_t channels : {3, 20, 128}) {
    for (bool relu : {false, true}) {
      for (bool residual : {false, true}) {
        SCOPED_TRACE(std::to_string(channels) + (relu ? " relu" : "") + (residual ? " res" : ""));
        const int64_t batch = 3, length = 7;
        auto x = (torch::randn({batch, length, channels}) * 3 + 1).requires_grad_(true);
        auto gamma = torch::randn({channels}).requires_grad_(true);
        auto beta = torch::randn({channels}).requires_grad_(true);
        auto res = torch::randn({batch, length, channels}).requires_grad_(true);
        auto z = at::group_norm(x.transpose(1, 2), 1, gamma, beta, 1e-5).transpose(1, 2);
        if (residual) z = z + res;
        auto y = relu ? z.relu() : z;
        auto dy = torch::randn(y.sizes());  // contiguous (randn_like keeps y's strides)
        y.backward(dy);
        auto yc = y.detach().contiguous();
        auto dx = torch::empty_like(yc);
        auto dres = torch::empty_like(yc);
        auto dgamma = torch::empty({batch, channels});
        auto dbeta = torch::empty({batch, channels});
        kernels::group_norm1_backward(x.detach().data_ptr<float>(), yc.data_ptr<float>(),
                                      dy.data_ptr<float>(), gamma.detach().data_ptr<float>(),
                                      dx.data_ptr<float>(), dres.data_ptr<float>(),
                                      dgamma.data_ptr<float>(), dbeta.data_ptr<float>(), batch,
                                      length, channels, 1e-5f, relu);
        EXPECT_LT(max_abs_diff(dx, x.grad()), 1e-5 * (1 + x.grad().abs().max().item<double>()));
        EXPECT_LT(max_abs_diff(dgamma.sum(0), gamma.grad()), 1e-4);
        EXPECT_LT(max_abs_diff(dbeta.sum(0), beta.grad()), 1e-4);
        const auto dz = relu ? dy * (yc > 0) : dy;
        EXPECT_TRUE(torch::equal(dres, dz));
        if (residual) {
          EXPECT_TRUE(torch::equal(dres, res.grad()));
        }
        // In place over dy.
        auto dy2 = dy.clone();
        kernels::group_norm1_backward(x.detach().data_ptr<float>(), yc.data_ptr<float>(),
                                      dy2.data_ptr<float>(), gamma.detach().data_ptr<float>(),
                                      dy2.data_ptr<float>(), nullptr, dgamma.data_ptr<float>(),
                                      dbeta.data_ptr<float>(), batch, length, channels, 1e-5f,
                                      relu);
        EXPECT_TRUE(torch::equal(dy2, dx));
      }
    }
  }
}

// Relative error of `ours` against `expected`: the norm of the difference over the norm of
// expected.
double relative_error(const torch::Tensor& ours, const torch::Tensor& expected) {
  return (ours - expected).norm().item<double>() / (expected.norm().item<double>() + 1e-30);
}

TEST(ActorNetTrainKernelsTest, ConvNormMatchesTheAtenModulesAndTheirGradients) {
  // Seeded before the modules are built: their initial weights come from the global generator,
  // which LibTorch seeds nondeterministically per process.
  torch::manual_seed(201);
  // Kernel 3 and the downsampling kernel 1, strides 1 and 2, with and without residual and ReLU;
  // the first layer's 14 input channels (d_x and d_W on ATen's mm: 3 x 14 is no multiple of 16).
  struct Case {
    int64_t cin, cout, kernel, stride, length;
    bool residual, relu;
  };
  for (const auto& c : std::vector<Case>{{14, 32, 3, 1, 48, false, true},
                                         {14, 32, 1, 1, 48, false, false},
                                         {32, 64, 3, 2, 48, false, true},
                                         {32, 64, 1, 2, 47, false, false},
                                         {64, 64, 3, 1, 24, true, true},
                                         {128, 128, 3, 1, 5, true, false},
                                         {256, 128, 3, 1, 6, false, false},
                                         {16, 16, 3, 2, 1, false, true}}) {
    SCOPED_TRACE(std::to_string(c.cin) + "->" + std::to_string(c.cout) + " k" +
                 std::to_string(c.kernel) + " s" + std::to_string(c.stride) + " L" +
                 std::to_string(c.length) + (c.residual ? " res" : "") + (c.relu ? " relu" : ""));
    torch::nn::Conv1d conv(torch::nn::Conv1dOptions(c.cin, c.cout, c.kernel)
                               .stride(c.stride)
                               .padding(c.kernel / 2)
                               .bias(false));
    torch::nn::GroupNorm norm(torch::nn::GroupNormOptions(1, c.cout));
    perturb(*conv, 6);
    perturb(*norm, 7);
    ASSERT_TRUE(channels_last::train_kernels_take(*conv, *norm));
    const int64_t batch = 5;
    const int64_t out_length = kernels::conv3_out_length(c.length, c.stride);
    auto x = torch::randn({batch, c.cin, c.length});
    auto res = torch::randn({batch, c.cout, out_length});
    auto dy = torch::randn({batch, c.cout, out_length});
    // ATen, in the reference's [B, C, L] layout.
    auto xa = x.clone().requires_grad_(true);
    auto ra = res.clone().requires_grad_(true);
    auto ya = norm(conv(xa));
    if (c.residual) ya = ya + ra;
    if (c.relu) ya = ya.relu();
    ya.backward(dy);
    const auto grads_a = std::vector<torch::Tensor>{
        conv->weight.grad().clone(), norm->weight.grad().clone(), norm->bias.grad().clone()};
    for (auto& p : conv->parameters()) p.mutable_grad().reset();
    for (auto& p : norm->parameters()) p.mutable_grad().reset();
    // Ours, channels last.
    auto xo = channels_last_of(x).requires_grad_(true);
    auto ro = channels_last_of(res).requires_grad_(true);
    auto yo =
        channels_last::conv_norm_train(xo, *conv, *norm, c.residual ? ro : torch::Tensor(), c.relu);
    ASSERT_TRUE(yo.requires_grad());
    EXPECT_LT(relative_error(yo, channels_last_of(ya.detach())), 1e-6);
    yo.backward(channels_last_of(dy));
    EXPECT_LT(relative_error(xo.grad(), channels_last_of(xa.grad())), 1e-5);
    EXPECT_LT(relative_error(conv->weight.grad(), grads_a[0]), 1e-5);
    EXPECT_LT(relative_error(norm->weight.grad(), grads_a[1]), 1e-5);
    EXPECT_LT(relative_error(norm->bias.grad(), grads_a[2]), 1e-5);
    if (c.residual) {
      EXPECT_LT(relative_error(ro.grad(), channels_last_of(ra.grad())), 1e-6);
    } else {
      EXPECT_FALSE(ro.grad().defined());
    }
  }
}

TEST(ActorNetTrainKernelsTest, ConvNormRefusesWhatItDoesNotTake) {
  torch::nn::Conv1d biased(torch::nn::Conv1dOptions(16, 32, 3).padding(1).bias(true));
  torch::nn::Conv1d narrow(torch::nn::Conv1dOptions(16, 24, 3).padding(1).bias(false));
  torch::nn::Conv1d wide(torch::nn::Conv1dOptions(16, 32, 5).padding(2).bias(false));
  torch::nn::Conv1d fine(torch::nn::Conv1dOptions(16, 32, 3).padding(1).bias(false));
  torch::nn::GroupNorm norm24(torch::nn::GroupNormOptions(1, 24));
  torch::nn::GroupNorm norm32(torch::nn::GroupNormOptions(1, 32));
  torch::nn::GroupNorm groups2(torch::nn::GroupNormOptions(2, 32));
  EXPECT_FALSE(channels_last::train_kernels_take(*biased, *norm32));
  EXPECT_FALSE(channels_last::train_kernels_take(*narrow, *norm24));  // 24 output channels
  EXPECT_FALSE(channels_last::train_kernels_take(*wide, *norm32));
  EXPECT_FALSE(channels_last::train_kernels_take(*fine, *groups2));
  // Beyond the packed kernels' 1024: 1040 output channels, or 344 x 3 GEMM columns.
  torch::nn::Conv1d many(torch::nn::Conv1dOptions(16, 1040, 3).padding(1).bias(false));
  torch::nn::Conv1d deep(torch::nn::Conv1dOptions(344, 32, 3).padding(1).bias(false));
  torch::nn::GroupNorm norm1040(torch::nn::GroupNormOptions(1, 1040));
  EXPECT_FALSE(channels_last::train_kernels_take(*many, *norm1040));
  EXPECT_FALSE(channels_last::train_kernels_take(*deep, *norm32));
  ASSERT_TRUE(channels_last::train_kernels_take(*fine, *norm32));
  // Inputs of the wrong layout are an error, not wrong numbers.
  EXPECT_THROW(channels_last::conv_norm_train(torch::randn({2, 16, 8}).transpose(1, 2), *fine,
                                              *norm32, {}, true),
               std::exception);
  EXPECT_THROW(channels_last::conv_norm_train(torch::randn({2, 8, 15}), *fine, *norm32, {}, true),
               std::exception);
  EXPECT_THROW(channels_last::conv_norm_train(torch::randn({2, 8, 16}), *fine, *norm32,
                                              torch::randn({2, 7, 32}), true),
               std::exception);
}

// The sum of squares of the output and the gradient of every parameter, on the path the ActorNet
// takes at its settings.
std::pair<torch::Tensor, std::map<std::string, torch::Tensor>> output_and_grads(
    ActorNet& net, const torch::Tensor& x) {
  net->zero_grad();
  auto out = net(x);
  (out * torch::linspace(-1, 2, out.size(1))).square().sum().backward();
  std::map<std::string, torch::Tensor> grads;
  for (const auto& item : net->named_parameters()) {
    if (item.value().grad().defined()) grads[item.key()] = item.value().grad().clone();
  }
  return {out.detach(), grads};
}

// The bounds hold for a given draw of weights, not for every one: over 40 draws (seeds 0-39 of
// the 14/128/4 configuration, batches 3 and 17), 77 of the 80 cases agreed within 1.2e-6 and 3
// differed by 2.5e-4 to 3.5e-3 in one parameter's gradient. There a pre-activation lies within
// float rounding of zero, and the two fp32 paths take different sides of a ReLU. Against a
// float64 computation, ATen's fp32 gradient was the one that differed in two of the three cases.
// Unseeded, the test drew new weights in every process and failed in 2 of 12 runs under load.
TEST(ActorNetTrainKernelsTest, GradientsEqualTheAtenPath) {
  // Seeded before the modules are built: their initial weights come from the global generator,
  // which LibTorch seeds nondeterministically per process.
  torch::manual_seed(202);
  for (auto [channels, hidden, scales, length] :
       std::vector<std::tuple<int64_t, int64_t, int64_t, int64_t>>{
           {14, 128, 4, 48}, {6, 32, 3, 60}, {3, 32, 1, 5}}) {
    ActorNet net(ActorNetOptions().in_channels(channels).hidden_size(hidden).n_fpn_scale(scales));
    perturb(*net, 8);
    net->set_train_kernels(true);
    for (int64_t batch : {1, 3, 17}) {
      SCOPED_TRACE(std::to_string(channels) + "/" + std::to_string(hidden) + "/" +
                   std::to_string(scales) + " L" + std::to_string(length) + " B" +
                   std::to_string(batch));
      auto x = torch::randn({batch, channels, length});
      ASSERT_TRUE(net->train_kernels_applicable(x));
      net->set_inference_kernels(false);
      const auto [expected, expected_grads] = output_and_grads(net, x);
      net->set_inference_kernels(true);
      const auto [ours, grads] = output_and_grads(net, x);
      EXPECT_LT(relative_error(ours, expected), 1e-6);
      ASSERT_EQ(grads.size(), expected_grads.size());
      double diff = 0, norm = 0;
      for (const auto& [name, g] : expected_grads) {
        ASSERT_TRUE(grads.count(name)) << name;
        EXPECT_LT(relative_error(grads.at(name), g), 1e-4) << name;
        diff += (grads.at(name) - g).square().sum().item<double>();
        norm += g.square().sum().item<double>();
      }
      EXPECT_LT(std::sqrt(diff / norm), 1e-5);
    }
  }
}

TEST(ActorNetTrainKernelsTest, OffByDefault) {
  // Seeded before the modules are built: their initial weights come from the global generator,
  // which LibTorch seeds nondeterministically per process.
  torch::manual_seed(203);
  ActorNet net(ActorNetOptions{});
  perturb(*net, 11);
  auto x = torch::randn({5, 14, 48});
  ASSERT_TRUE(net->train_kernels_applicable(x));
  const auto [by_default, default_grads] = output_and_grads(net, x);
  net->set_inference_kernels(false);  // the ATen modules
  const auto [aten, aten_grads] = output_and_grads(net, x);
  EXPECT_TRUE(torch::equal(by_default, aten));
  for (const auto& [name, g] : aten_grads) EXPECT_TRUE(torch::equal(default_grads.at(name), g));
  net->set_inference_kernels(true);
  net->set_train_kernels(true);
  const auto [ours, grads] = output_and_grads(net, x);
  EXPECT_FALSE(torch::equal(ours, aten));  // another path: other rounding
  EXPECT_LT(relative_error(ours, aten), 1e-6);
}

TEST(ActorNetTrainKernelsTest, InputGradientsAndFrozenBlocks) {
  // Seeded before the modules are built: their initial weights come from the global generator,
  // which LibTorch seeds nondeterministically per process.
  torch::manual_seed(204);
  ActorNet net(ActorNetOptions{});
  perturb(*net, 9);
  net->set_train_kernels(true);
  // Only the output block trains: the frozen blocks run without gradients, the rest with.
  for (auto& item : net->named_parameters()) {
    item.value().requires_grad_(item.key().rfind("output.", 0) == 0);
  }
  auto x = torch::randn({4, 14, 48});
  ASSERT_TRUE(net->train_kernels_applicable(x));
  net->set_inference_kernels(false);
  const auto [expected, expected_grads] = output_and_grads(net, x);
  net->set_inference_kernels(true);
  const auto [ours, grads] = output_and_grads(net, x);
  EXPECT_LT(relative_error(ours, expected), 1e-6);
  ASSERT_EQ(grads.size(), expected_grads.size());
  ASSERT_FALSE(grads.empty());
  for (const auto& [name, g] : expected_grads) {
    EXPECT_EQ(name.rfind("output.", 0), 0u) << name;
    EXPECT_LT(relative_error(grads.at(name), g), 1e-5) << name;
  }
  // Nothing trains and the input needs no gradient: not this path. The input's gradient alone:
  for (auto& p : net->parameters()) p.requires_grad_(false);
  EXPECT_FALSE(net->train_kernels_applicable(x));
  auto xa = x.clone().requires_grad_(true);
  auto xo = x.clone().requires_grad_(true);
  ASSERT_TRUE(net->train_kernels_applicable(xo));
  net->set_inference_kernels(false);
  net(xa).sum().backward();
  net->set_inference_kernels(true);
  net(xo).sum().backward();
  EXPECT_LT(relative_error(xo.grad(), xa.grad()), 1e-5);
}

TEST(ActorNetTrainKernelsTest, GradientsDoNotDependOnTheThreadCount) {
  // Seeded before the modules are built: their initial weights come from the global generator,
  // which LibTorch seeds nondeterministically per process.
  torch::manual_seed(205);
  ActorNet net(ActorNetOptions{});
  perturb(*net, 10);
  net->set_train_kernels(true);
  auto x = torch::randn({13, 14, 48});
  const int before = at::get_num_threads();
  at::set_num_threads(1);
  const auto [one, one_grads] = output_and_grads(net, x);
  at::set_num_threads(2);
  const auto [two, two_grads] = output_and_grads(net, x);
  at::set_num_threads(before);
  EXPECT_TRUE(torch::equal(one, two));
  for (const auto& [name, g] : one_grads) EXPECT_TRUE(torch::equal(two_grads.at(name), g)) << name;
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
  // Seeded before the modules are built: their initial weights come from the global generator,
  // which LibTorch seeds nondeterministically per process.
  torch::manual_seed(206);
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
  // Seeded before the modules are built: their initial weights come from the global generator,
  // which LibTorch seeds nondeterministically per process.
  torch::manual_seed(207);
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
  // Seeded before the modules are built: their initial weights come from the global generator,
  // which LibTorch seeds nondeterministically per process.
  torch::manual_seed(208);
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

TEST(ActorNetKernelsTest, InferenceKernelsOnlyWithoutGradients) {
  // Seeded before the modules are built: their initial weights come from the global generator,
  // which LibTorch seeds nondeterministically per process.
  torch::manual_seed(209);
  ActorNet net(ActorNetOptions{});
  perturb(*net, 5);
  auto x = torch::randn({4, 14, 48});
  // Parameters require grad and grad mode is on: the inference kernels do not apply, autograd
  // works.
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
