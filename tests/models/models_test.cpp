// Unit tests of the SIMPL model: structure, shapes, path equivalence, batching, gradients and
// dropout semantics. Random weights and inputs; the golden comparison is models_golden_test.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <numeric>

#include "jp/core/check.h"
#include "jp/models/decoders/bezier.h"
#include "jp/models/decoders/mlp_decoder.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/models/threads.h"
#include "model_test_util.h"

namespace jp::models {
namespace {

using testing::diff_outputs;
using testing::max_abs_diff;
using testing::random_batch;

SimplModel make_model(uint64_t seed, SimplOptions options = {}) {
  torch::manual_seed(seed);
  SimplModel model(options);
  // Perturb every parameter (as the golden checkpoint does) so that LN affines and zero-init
  // biases are exercised too.
  torch::NoGradGuard no_grad;
  for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.05);
  model->prepare_inference();
  return model;
}

ModelOutput run(SimplModel& model, const data::SceneBatch& batch, FusionPath path) {
  torch::NoGradGuard no_grad;
  model->set_fusion_path(path);
  return model->forward(batch);
}

TEST(SimplModelTest, ParameterCountNamesAndNoBuffers) {
  SimplModel model;
  const auto params = model->named_parameters();
  EXPECT_EQ(params.size(), 240u);
  int64_t total = 0;
  for (const auto& p : params) total += p.value().numel();
  EXPECT_EQ(total, 2646481);  // simpl-spec.md §3
  EXPECT_TRUE(model->named_buffers().is_empty());
  EXPECT_EQ(params.keys().front(), "actor_net.groups.0.0.conv1.weight");
  EXPECT_EQ(params.keys()[140], "fusion_net.fuse_scene.fusion.0.multihead_attn.in_proj_weight");
  EXPECT_EQ(params.keys().back(), "pred_net.reg.6.bias");
  // The last SFT layer has no edge update parameters.
  EXPECT_EQ(params.find("fusion_net.fuse_scene.fusion.3.proj_edge.0.weight"), nullptr);
  EXPECT_NE(params.find("fusion_net.fuse_scene.fusion.2.norm_edge.bias"), nullptr);
}

TEST(SimplModelTest, OutputShapesAndProbabilities) {
  auto model = make_model(1);
  for (auto [na, nl] : std::vector<std::pair<int64_t, int64_t>>{
           {1, 0}, {1, 1}, {2, 1}, {3, 7}, {16, 64}, {5, 33}}) {
    auto batch = random_batch({{na, nl}}, 10 + static_cast<uint64_t>(na * 100 + nl));
    for (auto path : {FusionPath::kReference, FusionPath::kFactorized, FusionPath::kFused}) {
      SCOPED_TRACE(std::to_string(na) + "/" + std::to_string(nl) + " " + to_string(path));
      auto out = run(model, batch, path);
      EXPECT_EQ(out.probs.sizes(), (std::vector<int64_t>{na, 6}));
      EXPECT_EQ(out.trajectories.sizes(), (std::vector<int64_t>{na, 6, 60, 2}));
      EXPECT_EQ(out.velocities.sizes(), (std::vector<int64_t>{na, 6, 60, 2}));
      EXPECT_EQ(out.control_points.sizes(), (std::vector<int64_t>{na, 6, 8, 2}));
      EXPECT_LT(max_abs_diff(out.probs.sum(1), torch::ones({na})), 1e-5);
      EXPECT_TRUE(torch::isfinite(out.trajectories).all().item<bool>());
      EXPECT_EQ(out.num_actors, std::vector<int64_t>{na});
    }
  }
}

TEST(SimplModelTest, FactorizedAndFusedPathsEqualReference) {
  auto model = make_model(2);
  for (auto [na, nl] : std::vector<std::pair<int64_t, int64_t>>{{1, 1}, {4, 9}, {20, 46}}) {
    SCOPED_TRACE(std::to_string(na) + "/" + std::to_string(nl));
    auto batch = random_batch({{na, nl}}, 7 + static_cast<uint64_t>(na));
    auto ref = run(model, batch, FusionPath::kReference);
    auto fact = run(model, batch, FusionPath::kFactorized);
    auto fused = run(model, batch, FusionPath::kFused);
    EXPECT_LT(diff_outputs(ref, fact).max(), 2e-5);
    EXPECT_LT(diff_outputs(ref, fused).max(), 2e-5);
    // The oracle is not trivially equal to them: outputs do depend on the inputs.
    auto other = random_batch({{na, nl}}, 99);
    EXPECT_GT(diff_outputs(ref, run(model, other, FusionPath::kReference)).trajectories, 1e-3);
  }
}

// The inference kernels (packed GEMMs, fused SFT, ActorNet kernels) of every ISA this CPU has,
// against the same model with autograd on: then every Linear runs at::linear and ActorNet and the
// SFT layers their ATen modules.
TEST(SimplModelTest, InferenceKernelsOfEveryIsaEqualTheAutogradPath) {
  auto model = make_model(11);
  auto batch = random_batch({{5, 17}, {12, 30}}, 13);
  model->set_fusion_path(FusionPath::kReference);
  ModelOutput autograd_out;
  {
    torch::AutoGradMode grad(true);
    autograd_out = model->forward(batch);
    ASSERT_TRUE(autograd_out.trajectories.requires_grad());
  }
  for (auto isa :
       {kernels::KernelIsa::kGeneric, kernels::KernelIsa::kAvx2, kernels::KernelIsa::kAvx512}) {
    if (!kernels::isa_supported(isa)) continue;
    SCOPED_TRACE(kernels::isa_name(isa));
    model->prepare_inference(isa);
    const auto fused = run(model, batch, FusionPath::kFused);
    EXPECT_LT(diff_outputs(autograd_out, fused).max(), 2e-5);
  }
  EXPECT_THROW(model->prepare_inference(static_cast<kernels::KernelIsa>(99)), std::exception);
}

// prepare_inference packs the kernels' weights into the modules; train() drops them, and a
// changed weight stops its packs being used. Without packs the fused path runs ATen: same maths.
TEST(SimplModelTest, PreparedWeightsAreUsedUntilTrainOrAChange) {
  auto model = make_model(21);  // prepared
  const int64_t packs = inference_pack_count(*model);
  EXPECT_GT(packs, 0);
  const auto batch = random_batch({{5, 17}, {9, 20}}, 3);
  auto& stack = model->fusion_net->fuse_scene;
  const auto tokens = torch::randn({22, 128});
  const auto edge = torch::randn({22, 22, 128});
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(stack->fused_applicable(tokens, edge));
  EXPECT_TRUE(model->actor_net->kernels_applicable(batch.actors));
  const auto prepared = run(model, batch, FusionPath::kFused);

  model->train();
  EXPECT_EQ(inference_pack_count(*model), 0);
  model->eval();
  EXPECT_FALSE(stack->fused_applicable(tokens, edge));
  EXPECT_FALSE(model->actor_net->kernels_applicable(batch.actors));
  EXPECT_LT(diff_outputs(prepared, run(model, batch, FusionPath::kFused)).max(), 2e-5);

  model->prepare_inference();
  EXPECT_EQ(inference_pack_count(*model), packs);
  EXPECT_TRUE(stack->fused_applicable(tokens, edge));
  // An in-place change of one layer's weight (as load_state_dict makes): that layer leaves the
  // kernels, and the output follows the new weight.
  auto weight = model->named_parameters()["fusion_net.fuse_scene.fusion.2.proj_memory.0.weight"];
  weight.mul_(1.5);
  EXPECT_FALSE(stack->fused_applicable(tokens, edge));
  const auto changed = run(model, batch, FusionPath::kFused);
  EXPECT_GT(diff_outputs(prepared, changed).max(), 1e-3);
  EXPECT_LT(diff_outputs(changed, run(model, batch, FusionPath::kReference)).max(), 2e-5);
}

TEST(SimplModelTest, FusedPathIndependentOfTileSize) {
  const auto batch = random_batch({{7, 23}}, 5);
  auto reference_model = make_model(3);
  const auto ref = run(reference_model, batch, FusionPath::kReference);
  for (int64_t tile : {1, 2, 3, 5, 29, 1000}) {
    SCOPED_TRACE(tile);
    auto model = make_model(3, SimplOptions().fusion_tile_rows(tile));
    EXPECT_LT(diff_outputs(ref, run(model, batch, FusionPath::kFused)).max(), 2e-5);
  }
}

// Two threads split the fused SFT's tiles, the packed GEMMs' rows and the ActorNet kernels'
// actors dynamically (models/parallel.h): every output row is computed whole by one thread, so
// the forward is the same at one and at two threads, whichever thread took which part.
TEST(SimplModelTest, FusedForwardIsTheSameAtOneAndTwoThreads) {
  auto model = make_model(8);
  const auto batch = random_batch({{12, 61}, {3, 40}}, 9);
  const auto one = run(model, batch, FusionPath::kFused);
  jp::models::set_num_threads(2);
  for (int rep = 0; rep < 3; ++rep) {
    const auto two = run(model, batch, FusionPath::kFused);
    EXPECT_LT(diff_outputs(one, two).max(), 1e-6) << rep;
  }
  jp::models::set_num_threads(1);
}

TEST(SimplModelTest, FusedPathLeavesInputsUntouched) {
  auto model = make_model(4);
  auto batch = random_batch({{3, 5}}, 6);
  const auto rpe = batch.rpe[0].clone();
  const auto actors = batch.actors.clone();
  run(model, batch, FusionPath::kFused);
  EXPECT_TRUE(torch::equal(rpe, batch.rpe[0]));
  EXPECT_TRUE(torch::equal(actors, batch.actors));
}

TEST(SimplModelTest, BatchEqualsPerScene) {
  auto model = make_model(5);
  const std::vector<std::pair<int64_t, int64_t>> scenes = {{3, 11}, {1, 4}, {9, 30}, {2, 0}};
  const auto batch = random_batch(scenes, 21);
  for (auto path : {FusionPath::kReference, FusionPath::kFactorized, FusionPath::kFused}) {
    SCOPED_TRACE(to_string(path));
    const auto joint = run(model, batch, path);
    ASSERT_EQ(joint.batch_size(), 4);
    int64_t actor_row = 0;
    int64_t lane_row = 0;
    for (size_t b = 0; b < scenes.size(); ++b) {
      const auto [na, nl] = scenes[b];
      data::SceneBatch single;
      single.actors = batch.actors.narrow(0, actor_row, na);
      single.lanes = batch.lanes.narrow(0, lane_row, nl);
      single.rpe = {batch.rpe[b]};
      single.num_actors = {na};
      single.num_lanes = {nl};
      const auto alone = run(model, single, path);
      EXPECT_LT(diff_outputs(joint.scene(static_cast<int64_t>(b)), alone).max(), 1e-5) << b;
      actor_row += na;
      lane_row += nl;
    }
  }
}

TEST(SimplModelTest, LaneOutputsAgreeAcrossPaths) {
  auto model = make_model(6);
  const auto batch = random_batch({{4, 13}, {2, 6}}, 8);
  std::vector<EncoderOutput> outs;
  for (auto path : {FusionPath::kReference, FusionPath::kFactorized, FusionPath::kFused}) {
    torch::NoGradGuard no_grad;
    model->set_fusion_path(path);
    outs.push_back(model->encode(batch, /*need_lanes=*/true));
    EXPECT_EQ(outs.back().lanes.sizes(), (std::vector<int64_t>{19, 128}));
  }
  EXPECT_LT(max_abs_diff(outs[0].lanes, outs[1].lanes), 2e-5);
  EXPECT_LT(max_abs_diff(outs[0].lanes, outs[2].lanes), 2e-5);
  EXPECT_LT(max_abs_diff(outs[0].actors, outs[2].actors), 2e-5);
  // Without lanes requested the encoder leaves them undefined.
  torch::NoGradGuard no_grad;
  EXPECT_FALSE(model->encode(batch).lanes.defined());
}

TEST(SimplModelTest, GradientsOfFactorizedPathMatchReference) {
  // Eval mode (no dropout) with autograd: the factorised path must give the same gradients.
  const auto batch = random_batch({{3, 4}, {2, 3}}, 31);
  std::vector<std::map<std::string, torch::Tensor>> grads;
  for (auto path : {FusionPath::kReference, FusionPath::kFactorized, FusionPath::kFused}) {
    auto model = make_model(7);
    model->set_fusion_path(path);
    auto out = model->forward(batch);
    torch::manual_seed(77);
    auto loss = (out.trajectories * torch::randn_like(out.trajectories)).sum() +
                (out.probs * torch::randn_like(out.probs)).sum() +
                (out.velocities * torch::randn_like(out.velocities)).sum();
    loss.backward();
    std::map<std::string, torch::Tensor> g;
    for (const auto& p : model->named_parameters()) {
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      g[p.key()] = p.value().grad().clone();
    }
    grads.push_back(std::move(g));
  }
  double worst = 0;
  std::string worst_name;
  for (const auto& [name, g_ref] : grads[0]) {
    for (size_t k = 1; k < grads.size(); ++k) {
      const double scale = std::max(1.0, g_ref.abs().max().item<double>());
      const double d = max_abs_diff(g_ref, grads[k].at(name)) / scale;
      if (d > worst) {
        worst = d;
        worst_name = name;
      }
    }
  }
  EXPECT_LT(worst, 1e-4) << worst_name;
}

TEST(SimplModelTest, TrainModeDropoutSemanticsEqualReference) {
  // Same RNG stream: the factorised layer draws its dropout masks on tensors of the same shapes,
  // in the same order (attention weights, dropout2, FFN, dropout3) as nn.MultiheadAttention +
  // SftLayer do, so seeded train-mode outputs agree.
  torch::manual_seed(8);
  SftLayer layer(SftLayerOptions(128, 128).n_head(8).dropout(0.3));
  layer->train();
  const auto node = torch::randn({9, 128});
  const auto edge = torch::randn({9, 9, 128});
  torch::manual_seed(123);
  auto ref = layer->forward_reference(node, edge);
  torch::manual_seed(123);
  auto fact = layer->forward_factorized(node, edge);
  EXPECT_LT(max_abs_diff(ref.node, fact.node), 2e-5);
  EXPECT_LT(max_abs_diff(ref.edge, fact.edge), 2e-5);
  // Dropout is active: another seed changes the result; eval mode removes it.
  torch::manual_seed(124);
  EXPECT_GT(max_abs_diff(ref.node, layer->forward_factorized(node, edge).node), 1e-3);
  layer->eval();
  torch::NoGradGuard no_grad;
  auto a = layer->forward_factorized(node, edge);
  auto b = layer->forward_factorized(node, edge);
  EXPECT_TRUE(torch::equal(a.node, b.node));
}

TEST(SimplModelTest, TrainModeWithoutDropoutEqualsEval) {
  auto model = make_model(9, SimplOptions().dropout(0.0));
  const auto batch = random_batch({{3, 8}}, 12);
  const auto eval_out = run(model, batch, FusionPath::kReference);
  model->train();
  for (auto path : {FusionPath::kReference, FusionPath::kFactorized, FusionPath::kFused}) {
    EXPECT_LT(diff_outputs(eval_out, run(model, batch, path)).max(), 2e-5) << to_string(path);
  }
}

TEST(SimplModelTest, DoubleModelAgreesWithFloat) {
  auto model = make_model(10);
  const auto batch = random_batch({{3, 6}}, 13);
  const auto f32 = run(model, batch, FusionPath::kFused);
  model->to(torch::kFloat64);
  data::SceneBatch batch64 = batch;
  batch64.actors = batch.actors.to(torch::kFloat64);
  batch64.lanes = batch.lanes.to(torch::kFloat64);
  batch64.rpe = {batch.rpe[0].to(torch::kFloat64)};
  const auto f64 = run(model, batch64, FusionPath::kFused);  // falls back to the ATen path
  EXPECT_EQ(f64.trajectories.scalar_type(), torch::kFloat64);
  EXPECT_LT(diff_outputs(f32, f64).max(), 1e-4);
}

TEST(SimplModelTest, RejectsInconsistentBatches) {
  auto model = make_model(11);
  auto batch = random_batch({{3, 5}}, 14);
  auto bad = batch;
  bad.num_actors = {2};
  EXPECT_THROW(run(model, bad, FusionPath::kFused), ContractError);
  bad = batch;
  bad.actors = torch::randn({3, 13, 48});
  EXPECT_THROW(run(model, bad, FusionPath::kFused), ContractError);
  bad = batch;
  bad.rpe = {torch::randn({5, 7, 7})};
  EXPECT_THROW(run(model, bad, FusionPath::kFused), ContractError);
  bad = batch;
  bad.rpe.clear();
  EXPECT_THROW(run(model, bad, FusionPath::kFused), ContractError);
}

TEST(SimplOptionsTest, ValidateNamesTheField) {
  try {
    SimplOptions().n_scene_head(7).validate();
    FAIL() << "expected a ContractError";
  } catch (const ContractError& error) {
    EXPECT_NE(std::string(error.what()).find("n_scene_head"), std::string::npos);
  }
  EXPECT_THROW(SimplOptions().actor_steps(50).validate(), ContractError);  // 50 -> 25 -> 13
  EXPECT_NO_THROW(SimplOptions().validate());
  FusionPath path;
  EXPECT_TRUE(parse_fusion_path("factorized", &path));
  EXPECT_EQ(path, FusionPath::kFactorized);
  EXPECT_FALSE(parse_fusion_path("fast", &path));
}

TEST(SimplModelTest, ConfigurableWidths) {
  torch::manual_seed(12);
  SimplModel model(SimplOptions()
                       .d_actor(64)
                       .d_lane(48)
                       .d_rpe(32)
                       .d_embed(64)
                       .n_scene_layer(2)
                       .n_scene_head(4)
                       .num_modes(3)
                       .pred_steps(30)
                       .bezier_order(5));
  model->prepare_inference();
  const auto batch = random_batch({{4, 6}}, 15);
  const auto ref = run(model, batch, FusionPath::kReference);
  EXPECT_EQ(ref.trajectories.sizes(), (std::vector<int64_t>{4, 3, 30, 2}));
  EXPECT_EQ(ref.control_points.sizes(), (std::vector<int64_t>{4, 3, 6, 2}));
  EXPECT_LT(diff_outputs(ref, run(model, batch, FusionPath::kFused)).max(), 2e-5);
  EXPECT_LT(diff_outputs(ref, run(model, batch, FusionPath::kFactorized)).max(), 2e-5);
}

TEST(BezierTest, BasisProperties) {
  const auto basis = bezier_basis(7, 60);
  ASSERT_EQ(basis.position.sizes(), (std::vector<int64_t>{60, 8}));
  ASSERT_EQ(basis.derivative.sizes(), (std::vector<int64_t>{60, 7}));
  EXPECT_LT(max_abs_diff(basis.position.sum(1), torch::ones({60}, torch::kFloat64)), 1e-14);
  EXPECT_LT(max_abs_diff(basis.derivative.sum(1), torch::full({60}, 7.0, torch::kFloat64)), 1e-12);
  EXPECT_EQ(basis.position[0][0].item<double>(), 1.0);   // s = 0: control point 0
  EXPECT_EQ(basis.position[59][7].item<double>(), 1.0);  // s = 1: control point 7
  // Control points on a line with uniform spacing give uniform motion: traj = a + b s.
  MlpDecoder decoder(MlpDecoderOptions{});
  auto p = torch::arange(8, torch::kFloat32).view({1, 1, 8, 1}).repeat({1, 1, 1, 2});
  auto traj = torch::matmul(decoder->position_basis(p), p);
  auto s = torch::linspace(0, 7, 60).view({1, 1, 60, 1});
  EXPECT_LT(max_abs_diff(traj, s.expand({1, 1, 60, 2})), 1e-5);
}

}  // namespace
}  // namespace jp::models
