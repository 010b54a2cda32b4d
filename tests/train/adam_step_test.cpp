// train::adam_step against torch::optim::Adam::step(): the same parameters and state after several
// steps (with and without weight decay, a parameter without a gradient, a state taken over from
// Adam's own step), and version counters bumped for the packed-weight caches.
#include "jp/train/adam_step.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <vector>

#include "jp/models/threads.h"

namespace jp::train {
namespace {

std::vector<torch::Tensor> make_params(uint64_t seed) {
  torch::manual_seed(seed);
  return {torch::randn({128, 384}).requires_grad_(true), torch::randn({7}).requires_grad_(true),
          torch::randn({3, 5}).requires_grad_(true)};
}

// Gradients of step `step` (the last parameter gets none on odd steps).
void set_grads(std::vector<torch::Tensor>& params, int step) {
  torch::manual_seed(100 + step);
  for (size_t i = 0; i < params.size(); ++i) {
    if (i == 2 && step % 2 == 1) {
      params[i].mutable_grad() = torch::Tensor();
    } else {
      params[i].mutable_grad() = torch::randn_like(params[i]) * (1.0 + static_cast<double>(i));
    }
  }
}

// Parameters are O(1) and move by about lr per step: float rounding of the two orders of
// operations stays near 1e-7.
double max_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

TEST(AdamStep, EqualsAdamStepWithAndWithoutWeightDecay) {
  for (const double wd : {0.0, 0.01}) {
    auto ours = make_params(1);
    auto theirs = make_params(1);
    auto options = torch::optim::AdamOptions(3e-3).betas({0.9, 0.98}).eps(1e-7).weight_decay(wd);
    torch::optim::Adam a(ours, options), b(theirs, options);
    for (int step = 0; step < 6; ++step) {
      set_grads(ours, step);
      set_grads(theirs, step);
      // Steps 0-1 by Adam itself on both: adam_step then continues from Adam's state.
      if (step < 2) {
        a.step();
      } else {
        adam_step(a);
      }
      b.step();
    }
    for (size_t i = 0; i < ours.size(); ++i) {
      EXPECT_LT(max_diff(ours[i].detach(), theirs[i].detach()), 1e-6) << "wd " << wd << ", " << i;
    }
    EXPECT_EQ(a.state().size(), b.state().size());
    for (const auto& [key, state] : a.state()) {
      (void)key;
      const auto& s = static_cast<const torch::optim::AdamParamState&>(*state);
      // The third parameter had a gradient on even steps only.
      EXPECT_EQ(s.step(), s.exp_avg().sizes() == ours[2].sizes() ? 3 : 6);
    }
  }
}

TEST(AdamStep, StartsFromNoStateAndKeepsTheStateAdamExports) {
  auto ours = make_params(2);
  auto theirs = make_params(2);
  torch::optim::Adam a(ours, torch::optim::AdamOptions(1e-3));
  torch::optim::Adam b(theirs, torch::optim::AdamOptions(1e-3));
  set_grads(ours, 0);
  set_grads(theirs, 0);
  const auto version = ours[0]._version();
  adam_step(a);
  b.step();
  EXPECT_GT(ours[0]._version(), version);  // the packed-weight caches see the change
  // After one step exp_avg = (1 - beta1) grad, as the trainer's golden test relies on.
  for (size_t i = 0; i < ours.size(); ++i) {
    EXPECT_LT(max_diff(ours[i].detach(), theirs[i].detach()), 1e-6) << i;
  }
  ASSERT_EQ(a.state().size(), 3u);
  for (auto& p : ours) {
    bool found = false;
    for (const auto& [key, state] : a.state()) {
      (void)key;
      const auto& s = static_cast<const torch::optim::AdamParamState&>(*state);
      if (s.exp_avg().sizes() == p.sizes()) {
        found = true;
        EXPECT_EQ(s.step(), 1);
      }
    }
    EXPECT_TRUE(found);
  }
  // Adam itself continues from adam_step's state without resetting it.
  set_grads(ours, 2);
  set_grads(theirs, 2);
  a.step();
  b.step();
  for (size_t i = 0; i < ours.size(); ++i) {
    EXPECT_LT(max_diff(ours[i].detach(), theirs[i].detach()), 1e-6) << i;
  }
}

// The elements of all parameters are split over the threads as one range: with many parameters
// of odd sizes the chunks start and end inside parameters. Every element must be updated once,
// the same at one and two threads, and as Adam::step() updates it.
TEST(AdamStep, AllParametersAsOneRangeAtOneAndTwoThreads) {
  const auto make = [] {
    torch::manual_seed(7);
    std::vector<torch::Tensor> params;
    for (int i = 0; i < 60; ++i) {
      params.push_back(torch::randn({1 + (i * 977) % 9001}).requires_grad_(true));
    }
    params.push_back(torch::randn({300, 257}).requires_grad_(true));
    return params;
  };
  auto one = make(), two = make(), theirs = make();
  const auto options = torch::optim::AdamOptions(1e-3).weight_decay(0.01);
  torch::optim::Adam a(one, options), b(two, options), c(theirs, options);
  for (int step = 0; step < 3; ++step) {
    for (auto* params : {&one, &two, &theirs}) {
      torch::manual_seed(200 + step);
      for (auto& p : *params) p.mutable_grad() = torch::randn_like(p);
    }
    jp::models::set_num_threads(1);
    adam_step(a);
    jp::models::set_num_threads(2);
    adam_step(b);
    jp::models::set_num_threads(1);
    c.step();
  }
  for (size_t i = 0; i < one.size(); ++i) {
    EXPECT_TRUE(torch::equal(one[i].detach(), two[i].detach())) << i;
    EXPECT_LT(max_diff(one[i].detach(), theirs[i].detach()), 1e-6) << i;
  }
}

}  // namespace
}  // namespace jp::train
