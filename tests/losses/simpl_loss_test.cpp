// SIMPL's loss and training-time evaluator against the reference values stored with the golden
// scenes (the reference LossFunc / evaluator on the golden model's eval-mode outputs), plus the
// rules of simpl-spec.md §4 on hand-made cases.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "jp/losses/simpl_loss.h"
#include "jp/train/simpl_evaluator.h"
#include "models/model_test_util.h"
#include "support/shared_dir.h"

namespace jp::losses {
namespace {

struct GoldenScene {
  std::string id;
  models::ModelOutput output;
  data::SceneTargets targets;
  nlohmann::json json;
};

GoldenScene golden_as_batch(const std::map<std::string, torch::Tensor>& g, nlohmann::json json) {
  GoldenScene scene;
  const int64_t na = g.at("out_cls").size(0);
  scene.output.probs = g.at("out_cls");
  scene.output.trajectories = g.at("out_reg");
  scene.output.velocities = g.at("out_vel");
  scene.output.control_points = g.at("out_param");
  scene.output.num_actors = {na};
  scene.targets.pos_fut = g.at("TRAJS_POS_FUT");
  scene.targets.ang_fut = g.at("TRAJS_ANG_FUT");
  scene.targets.vel_fut = g.at("TRAJS_VEL_FUT");
  scene.targets.has_fut = g.at("PAD_FUT").to(torch::kBool);
  scene.targets.train_mask = g.at("TRAIN_MASK");
  scene.targets.yaw_loss_mask = g.at("YAW_LOSS_MASK");
  scene.targets.num_actors = {na};
  scene.json = std::move(json);
  return scene;
}

std::vector<GoldenScene> golden_scenes() {
  std::vector<GoldenScene> out;
  const auto dir = *jp::testing::shared_dir() / "golden" / "scenes";
  for (const auto& scenario_dir : jp::testing::shared_scenario_dirs()) {
    const std::string id = scenario_dir.filename().string();
    std::ifstream in(dir / (id + ".json"));
    auto json = nlohmann::json::parse(in);
    if (!json.contains("loss") || json["loss"].is_null()) continue;  // test split: no future
    auto scene = golden_as_batch(jp::testing::load_tensor_dict(dir / (id + ".pt")), json);
    scene.id = id;
    out.push_back(std::move(scene));
  }
  return out;
}

void expect_rel(double ours, double ref, double rel, const std::string& what) {
  EXPECT_NEAR(ours, ref, rel * std::max(1.0, std::abs(ref))) << what;
}

TEST(SimplLossGolden, EveryTermMatchesTheReference) {
  JP_REQUIRE_SHARED();
  const auto scenes = golden_scenes();
  ASSERT_GE(scenes.size(), 5u);
  for (const auto& scene : scenes) {
    const auto terms = simpl_loss(scene.output, scene.targets);
    const auto& ref = scene.json["loss"];
    expect_rel(terms.loss.item<double>(), ref["loss"].get<double>(), 1e-5, scene.id + " loss");
    expect_rel(terms.cls_loss.item<double>(), ref["cls_loss"].get<double>(), 1e-5, scene.id + " cls");
    expect_rel(terms.reg_loss.item<double>(), ref["reg_loss"].get<double>(), 1e-5, scene.id + " reg");
    expect_rel(terms.yaw_loss.item<double>(), ref["yaw_loss"].get<double>(), 1e-5, scene.id + " yaw");
  }
}

TEST(SimplEvaluatorGolden, FocalMetricsMatchTheReferenceEvaluator) {
  JP_REQUIRE_SHARED();
  const auto scenes = golden_scenes();
  ASSERT_GE(scenes.size(), 5u);
  train::SimplEvalMetrics all;
  double brier_k_sum = 0;
  for (const auto& scene : scenes) {
    const auto m = train::evaluate_simpl(scene.output, scene.targets);
    const auto& ref = scene.json["evaluator"];
    ASSERT_EQ(m.num_scenes, 1);
    // The reference scores float32 outputs in float64, as we do: agreement to rounding.
    expect_rel(m.minade_1, ref["minade_1"].get<double>(), 1e-6, scene.id + " minade_1");
    expect_rel(m.minfde_1, ref["minfde_1"].get<double>(), 1e-6, scene.id + " minfde_1");
    expect_rel(m.mr_1, ref["mr_1"].get<double>(), 0, scene.id + " mr_1");
    expect_rel(m.brier_fde_1, ref["brier_fde_1"].get<double>(), 1e-6, scene.id + " brier_1");
    expect_rel(m.minade_k, ref["minade_k"].get<double>(), 1e-6, scene.id + " minade_k");
    expect_rel(m.minfde_k, ref["minfde_k"].get<double>(), 1e-6, scene.id + " minfde_k");
    expect_rel(m.mr_k, ref["mr_k"].get<double>(), 0, scene.id + " mr_k");
    expect_rel(m.brier_fde_k, ref["brier_fde_k"].get<double>(), 1e-6, scene.id + " brier_k");
    all.merge(m);
    brier_k_sum += ref["brier_fde_k"].get<double>();
  }
  EXPECT_EQ(all.num_scenes, static_cast<int64_t>(scenes.size()));
  EXPECT_NEAR(all.brier_fde_k, brier_k_sum / static_cast<double>(scenes.size()), 1e-5);
}

TEST(SimplLossGolden, BatchLossPoolsActorsOfAllScenes) {
  JP_REQUIRE_SHARED();
  const auto scenes = golden_scenes();
  ASSERT_GE(scenes.size(), 2u);
  // Two scenes concatenated: the regression term is pooled over valid steps of both (§4: the
  // loss runs over all actors of all samples), so it equals the step-weighted mean.
  const auto& a = scenes[0];
  const auto& b = scenes[1];
  models::ModelOutput out;
  out.probs = torch::cat({a.output.probs, b.output.probs});
  out.trajectories = torch::cat({a.output.trajectories, b.output.trajectories});
  out.velocities = torch::cat({a.output.velocities, b.output.velocities});
  out.num_actors = {a.output.num_actors[0], b.output.num_actors[0]};
  data::SceneTargets t;
  t.pos_fut = torch::cat({a.targets.pos_fut, b.targets.pos_fut});
  t.ang_fut = torch::cat({a.targets.ang_fut, b.targets.ang_fut});
  t.has_fut = torch::cat({a.targets.has_fut, b.targets.has_fut});
  t.train_mask = torch::cat({a.targets.train_mask, b.targets.train_mask});
  t.yaw_loss_mask = torch::cat({a.targets.yaw_loss_mask, b.targets.yaw_loss_mask});
  t.num_actors = out.num_actors;
  const auto both = simpl_loss(out, t);
  const auto la = simpl_loss(a.output, a.targets);
  const auto lb = simpl_loss(b.output, b.targets);
  // Valid steps of the kept actors (those with a valid step >= 1).
  auto steps = [](const data::SceneTargets& x) {
    const auto keep = (x.has_fut.narrow(1, 1, x.has_fut.size(1) - 1).any(1));
    return x.has_fut.index_select(0, keep.nonzero().squeeze(1)).sum().item<double>();
  };
  const double sa = steps(a.targets), sb = steps(b.targets);
  const double pooled = (la.reg_loss.item<double>() * sa + lb.reg_loss.item<double>() * sb) / (sa + sb);
  EXPECT_NEAR(both.reg_loss.item<double>(), pooled, 1e-5 * pooled);
  EXPECT_EQ(both.num_actors, la.num_actors + lb.num_actors);
}

// One actor, K modes, T steps: mode k is the ground truth shifted by offsets[k] in x.
struct Toy {
  models::ModelOutput out;
  data::SceneTargets t;
};
Toy toy(const std::vector<double>& offsets, const std::vector<float>& probs, int64_t steps = 6) {
  Toy toy;
  const int64_t k = static_cast<int64_t>(offsets.size());
  auto gt = torch::zeros({1, steps, 2});
  gt.select(2, 0).copy_(torch::arange(steps, torch::kFloat32).unsqueeze(0));
  auto traj = gt.unsqueeze(1).repeat({1, k, 1, 1});
  for (int64_t m = 0; m < k; ++m) traj[0][m].select(1, 0).add_(offsets[static_cast<size_t>(m)]);
  toy.out.trajectories = traj.requires_grad_();
  toy.out.probs = torch::tensor(probs).view({1, k}).requires_grad_();
  toy.out.velocities = torch::ones({1, k, steps, 2});
  toy.out.num_actors = {1};
  toy.t.pos_fut = gt;
  toy.t.ang_fut = torch::zeros({1, steps, 2});
  toy.t.ang_fut.select(2, 0).fill_(1.0);  // heading +x
  toy.t.has_fut = torch::ones({1, steps}, torch::kBool);
  toy.t.train_mask = torch::ones({1}, torch::kBool);
  toy.t.yaw_loss_mask = torch::ones({1}, torch::kBool);
  toy.t.num_actors = {1};
  return toy;
}

TEST(SimplLoss, WinnerIsTheClosestEndpointAndOnlyItIsRegressed) {
  auto x = toy({3.0, 0.5, -1.0}, {0.5f, 0.2f, 0.3f});
  const auto terms = simpl_loss(x.out, x.t);
  // Winner: mode 1 (0.5 m off). SmoothL1(0.5) = 0.5 * 0.25 = 0.125 per step on x, 0 on y;
  // divided by the number of steps (not coordinates), times 0.9.
  EXPECT_NEAR(terms.reg_loss.item<double>(), 0.9 * 0.125, 1e-6);
  // Eligible pairs: modes 0 (2.5 m worse) and 2 (0.5 m worse): margins p1 - p0 = -0.3 and
  // p1 - p2 = -0.1, both < 0.2, so active; hinge mean = ((0.2 + 0.3) + (0.2 + 0.1)) / 2 = 0.4.
  EXPECT_NEAR(terms.cls_loss.item<double>(), 0.1 * 0.4, 1e-6);
  // Velocities (1, 1) vs heading (1, 0): (1 - cos 45°) / 2.
  EXPECT_NEAR(terms.yaw_loss.item<double>(), (1.0 - std::sqrt(0.5)) / 2.0, 1e-6);
  terms.loss.backward();
  const auto grad = x.out.trajectories.grad();
  EXPECT_GT(grad[0][1].abs().sum().item<double>(), 0.0);
  EXPECT_EQ(grad[0][0].abs().sum().item<double>(), 0.0);
  EXPECT_EQ(grad[0][2].abs().sum().item<double>(), 0.0);
}

TEST(SimplLoss, ClassificationIgnoresNearDuplicatesAndMissedActors) {
  // Mode 2 is within cls_ignore (0.2 m) of the winner: not pushed down.
  auto near = toy({3.0, 0.5, 0.6}, {0.2f, 0.3f, 0.5f});
  const double cls_near = simpl_loss(near.out, near.t).cls_loss.item<double>();
  EXPECT_NEAR(cls_near, 0.1 * (0.2 - (0.3 - 0.2)), 1e-6);  // only mode 0 is active
  // The best mode misses by >= 2 m: no classification at all.
  auto missed = toy({3.0, 2.5, 4.0}, {0.2f, 0.3f, 0.5f});
  EXPECT_NEAR(simpl_loss(missed.out, missed.t).cls_loss.item<double>(), 0.0, 1e-12);
}

TEST(SimplLoss, ActorsWithoutAValidStepBeyondTheFirstAreDropped) {
  auto x = toy({1.0, 0.5}, {0.5f, 0.5f});
  x.t.has_fut.fill_(false);
  x.t.has_fut[0][0] = true;  // only index 0 valid: dropped (§4.1)
  const auto terms = simpl_loss(x.out, x.t);
  EXPECT_EQ(terms.num_actors, 0);
  EXPECT_EQ(terms.loss.item<double>(), 0.0);
  terms.loss.backward();  // still a valid graph
  // Partial future: the winner is chosen at the last valid step, not the horizon.
  auto y = toy({1.0, 0.5}, {0.5f, 0.5f});
  y.out.trajectories.detach_();
  y.out.trajectories.requires_grad_(false);
  y.out.trajectories[0][0].narrow(0, 3, 3).fill_(100.0);  // mode 0 diverges after step 2
  y.t.has_fut.narrow(1, 3, 3).fill_(false);              // ... where the GT ends
  const auto best = best_mode_at_last_valid_step(y.out.trajectories, y.t.pos_fut, y.t.has_fut);
  EXPECT_EQ(best.item<int64_t>(), 1);
  const auto terms_y = simpl_loss(y.out, y.t);
  EXPECT_NEAR(terms_y.reg_loss.item<double>(), 0.9 * 0.125, 1e-6);
}

TEST(SimplEvaluator, RenormalisesTheTopKAndBreaksTiesByOrder) {
  // Two modes with equal endpoint error: the more probable one is first after sorting, and wins.
  auto x = toy({1.0, -1.0, 5.0}, {0.2f, 0.5f, 0.3f});
  const auto m = train::evaluate_simpl(x.out, x.t, {.k = 2});
  EXPECT_DOUBLE_EQ(m.minfde_k, 1.0);
  // Top-2 = modes 1 (0.5) and 2 (0.3); best = mode 1 with renormalised p = 0.625.
  EXPECT_NEAR(m.brier_fde_k, 1.0 + (1.0 - 0.5 / 0.8) * (1.0 - 0.5 / 0.8), 1e-6);
  EXPECT_DOUBLE_EQ(m.mr_k, 0.0);
  EXPECT_DOUBLE_EQ(m.minfde_1, 1.0);  // K = 1: the most probable mode
  EXPECT_DOUBLE_EQ(m.brier_fde_1, m.minfde_1);
}

}  // namespace
}  // namespace jp::losses
