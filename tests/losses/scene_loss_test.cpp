// The scene-level loss and the ELBO against hand-computed small cases.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "jp/losses/scene_loss.h"
#include "jp/losses/training_loss.h"

namespace jp::losses {
namespace {

// Scene 0: two actors, K = 2, T = 2 (gt actor 0 at the origin, actor 1 at (1, 1)); scene 1: one
// actor without any valid step.
struct Case {
  models::ModelOutput out;
  data::SceneTargets targets;
};

Case make_case() {
  Case c;
  auto traj = torch::zeros({3, 2, 2, 2});
  // mode 0: actor 0 (0.5, 0), (0, 0); actor 1 (1, 1), (3, 1)
  traj[0][0][0][0] = 0.5;
  traj[1][0] = torch::tensor({{1.0f, 1.0f}, {3.0f, 1.0f}});
  // mode 1: actor 0 (0, 0), (0, 2); actor 1 (1, 1), (1, 1)
  traj[0][1][1][1] = 2.0;
  traj[1][1] = torch::ones({2, 2});
  c.out.trajectories = traj.requires_grad_(true);
  c.out.probs = torch::full({3, 2}, 0.5);
  c.out.scene_logits = torch::tensor({{0.0f, static_cast<float>(std::log(3.0))}, {0.0f, 0.0f}})
                           .requires_grad_(true);
  c.out.num_actors = {2, 1};
  c.targets.pos_fut = torch::zeros({3, 2, 2});
  c.targets.pos_fut[1] = torch::ones({2, 2});
  c.targets.has_fut = torch::tensor({{true, true}, {true, true}, {false, false}});
  c.targets.train_mask = torch::ones({3}, torch::kBool);
  c.targets.num_actors = {2, 1};
  return c;
}

TEST(SceneLoss, HandComputedCase) {
  auto c = make_case();
  // SmoothL1 per valid step, summed over x and y: mode 0 = (0.125 + 1.5) / 4 valid steps,
  // mode 1 = 1.5 / 4. The best scene is mode 1; CE of logits (0, log 3) at class 1 = -log(3/4).
  const auto reg = scene_regression(c.out.trajectories, c.targets);
  EXPECT_NEAR(reg.per_mode[0][0].item<double>(), 1.625 / 4, 1e-6);
  EXPECT_NEAR(reg.per_mode[0][1].item<double>(), 1.5 / 4, 1e-6);
  EXPECT_TRUE(reg.valid[0].item<bool>());
  EXPECT_FALSE(reg.valid[1].item<bool>());  // no valid step: not part of the loss
  SceneLossOptions options;
  options.lambda_reg = 2.0;
  options.lambda_cls = 0.5;
  const auto terms = scene_loss(c.out, c.targets, options);
  EXPECT_NEAR(terms.reg_loss.item<double>(), 2.0 * 0.375, 1e-6);
  EXPECT_NEAR(terms.cls_loss.item<double>(), 0.5 * -std::log(0.75), 1e-6);
  EXPECT_NEAR(terms.loss.item<double>(), 0.75 + 0.5 * -std::log(0.75), 1e-6);
  EXPECT_EQ(terms.num_actors, 2);
  // Winner takes all: only mode 1 gets a regression gradient.
  terms.loss.backward();
  const auto g = c.out.trajectories.grad();
  EXPECT_EQ(g.select(1, 0).abs().sum().item<double>(), 0.0);
  EXPECT_GT(g.select(1, 1).abs().sum().item<double>(), 0.0);
  EXPECT_GT(c.out.scene_logits.grad()[0].abs().sum().item<double>(), 0.0);
  EXPECT_EQ(c.out.scene_logits.grad()[1].abs().sum().item<double>(), 0.0);
}

TEST(SceneLoss, MissingStepsAreLeftOutAndCanChangeTheWinner) {
  auto c = make_case();
  c.targets.has_fut[1][1] = false;  // actor 1's second step: mode 0's big error disappears
  const auto terms = scene_loss(c.out, c.targets, {1.0, 1.0});
  // mode 0: 0.125 / 3, mode 1: 1.5 / 3 -> winner mode 0; CE at class 0 = -log(1/4).
  EXPECT_NEAR(terms.reg_loss.item<double>(), 0.125 / 3, 1e-6);
  EXPECT_NEAR(terms.cls_loss.item<double>(), std::log(4.0), 1e-6);
}

TEST(SceneLoss, NeedsSceneLogitsAndMatchingShapes) {
  auto c = make_case();
  c.out.scene_logits = torch::Tensor();
  EXPECT_THROW(scene_loss(c.out, c.targets), ContractError);
  auto d = make_case();
  d.targets.pos_fut = torch::zeros({3, 5, 2});
  d.targets.has_fut = torch::ones({3, 5}, torch::kBool);
  EXPECT_THROW(scene_loss(d.out, d.targets), ContractError);
}

TEST(ElboLoss, IsTheRegressionPlusBetaTimesTheMeanKl) {
  auto c = make_case();
  c.out.trajectories = c.out.trajectories.detach().narrow(1, 1, 1).clone();  // K = 1 (mode 1)
  c.out.kl = torch::tensor({1.0f, 3.0f, 10.0f});
  const auto terms = elbo_loss(c.out, c.targets, 0.5);
  EXPECT_NEAR(terms.reg_loss.item<double>(), 0.375, 1e-6);
  // KL: mean over actors per scene (2 and 10), then over scenes (6), times beta.
  EXPECT_NEAR(terms.kl_loss.item<double>(), 0.5 * 6.0, 1e-6);
  EXPECT_NEAR(terms.loss.item<double>(), 0.375 + 3.0, 1e-6);
  LossConfig settings;
  settings.kind = LossKind::kElbo;
  settings.beta = 0.5;
  EXPECT_NEAR(training_loss(c.out, c.targets, settings).loss.item<double>(), 3.375, 1e-6);
  c.out.kl = torch::Tensor();
  EXPECT_THROW(elbo_loss(c.out, c.targets, 0.5), ContractError);
}

// loss.scored_only narrows SIMPL's loss too: the same as SIMPL's loss on a TRAIN_MASK holding the
// scored actors only (here actor 1 of scene 0).
TEST(LossKinds, ScoredOnlyNarrowsTheSimplLoss) {
  Case c = make_case();
  c.out.velocities = torch::ones({3, 2, 2, 2});
  c.targets.ang_fut = torch::zeros({3, 2, 2});
  c.targets.yaw_loss_mask = torch::ones({3}, torch::kBool);
  c.targets.scored_actor_indices = {{1}, {}};
  LossConfig settings;
  settings.kind = LossKind::kSimpl;
  const auto all = training_loss(c.out, c.targets, settings);
  settings.scene.scored_only = true;
  const auto scored = training_loss(c.out, c.targets, settings);
  data::SceneTargets narrowed = c.targets;
  narrowed.train_mask = torch::tensor({false, true, false});
  const auto expected = simpl_loss(c.out, narrowed, settings.simpl);
  EXPECT_EQ(all.num_actors, 2);
  EXPECT_EQ(scored.num_actors, 1);
  EXPECT_DOUBLE_EQ(scored.loss.item<double>(), expected.loss.item<double>());
  EXPECT_DOUBLE_EQ(scored.reg_loss.item<double>(), expected.reg_loss.item<double>());
  EXPECT_NE(scored.loss.item<double>(), all.loss.item<double>());
}

TEST(LossKinds, ParseAndPrint) {
  for (const auto* name : {"simpl", "scene", "elbo"}) {
    EXPECT_EQ(to_string(*parse_loss_kind(name)), std::string(name));
  }
  EXPECT_FALSE(parse_loss_kind("wta"));
  LossConfig bad;
  bad.beta = -1;
  EXPECT_FALSE(bad.validate());
}

}  // namespace
}  // namespace jp::losses
