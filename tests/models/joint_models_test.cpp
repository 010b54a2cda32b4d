// The joint models of the paper: Multi-MLP and Anchor Point Transformer decoders, the CVAE, the
// batched SFT layer they rely on, and the model registry.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <map>
#include <set>
#include <string>
#include <vector>

#include "jp/models/cvae/cvae_model.h"
#include "jp/models/decoders/anchor_transformer_decoder.h"
#include "jp/models/decoders/multi_mlp_decoder.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/layers/sft_layer.h"
#include "jp/models/model_factory.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/models/threads.h"
#include "model_test_util.h"

namespace jp::models {
namespace {

// Width 32, 2 SFT layers of 4 heads, no dropout.
ModelConfig small_config(int64_t modes = 6) {
  ModelConfig c;
  c.d_embed = 32;
  c.n_scene_layer = 2;
  c.n_scene_head = 4;
  c.num_modes = modes;
  c.dropout = 0.0;
  return c;
}

std::shared_ptr<MotionModelImpl> make(ModelKind kind, DecoderKind decoder, int64_t modes = 6) {
  ModelConfig spec = small_config(modes);
  spec.kind = kind;
  spec.decoder = decoder;
  spec.latent_dim = 8;
  spec.cvae_sft_layers = 1;
  torch::manual_seed(3);
  return make_model(spec);
}

// Fake targets for the actors of `batch`: a straight future with some missing steps.
data::SceneTargets make_targets(const data::SceneBatch& batch, int64_t steps = 60) {
  data::SceneTargets t;
  const int64_t m = batch.actors.size(0);
  auto s = torch::arange(1, steps + 1, torch::kFloat32) * 0.5;
  t.pos_fut =
      torch::stack({s, 0.1 * s}, -1).unsqueeze(0).repeat({m, 1, 1}) + torch::randn({m, 1, 2});
  t.has_fut = torch::ones({m, steps}, torch::kBool);
  if (m > 1) t.has_fut[1].narrow(0, 30, 30).fill_(false);
  t.train_mask = torch::ones({m}, torch::kBool);
  t.num_actors = batch.num_actors;
  return t;
}

class AllModels : public ::testing::TestWithParam<std::pair<ModelKind, DecoderKind>> {};

TEST_P(AllModels, OutputShapesForSeveralScenesAndModes) {
  const auto [kind, decoder] = GetParam();
  for (const int64_t modes : {1, 3, 6}) {
    auto model = make(kind, decoder, modes);
    model->prepare_inference();
    torch::NoGradGuard no_grad;
    const auto batch = jp::testing::random_batch({{3, 10}, {1, 4}, {7, 25}}, 11);
    const auto out = model->forward(batch);
    const int64_t m = 11;
    EXPECT_EQ(out.trajectories.sizes(), torch::IntArrayRef({m, modes, 60, 2}));
    EXPECT_EQ(out.velocities.sizes(), torch::IntArrayRef({m, modes, 60, 2}));
    EXPECT_EQ(out.control_points.sizes(), torch::IntArrayRef({m, modes, 8, 2}));
    EXPECT_EQ(out.probs.sizes(), torch::IntArrayRef({m, modes}));
    ASSERT_TRUE(out.scene_probs.defined());
    EXPECT_EQ(out.scene_probs.sizes(), torch::IntArrayRef({3, modes}));
    EXPECT_LT((out.scene_probs.sum(1) - 1).abs().max().item<double>(), 1e-5);
    EXPECT_LT((out.probs.sum(1) - 1).abs().max().item<double>(), 1e-5);
    EXPECT_TRUE(torch::isfinite(out.trajectories).all().item<bool>());
    // One scene alone gives the same rows as inside the batch (no leakage between scenes).
    const auto alone = model->forward(jp::testing::random_batch({{3, 10}}, 11));
    if (!model->generative()) {
      EXPECT_LT(jp::testing::max_abs_diff(alone.trajectories, out.scene(0).trajectories), 1e-4);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Kinds, AllModels,
                         ::testing::Values(std::pair{ModelKind::kSimpl, DecoderKind::kMlp},
                                           std::pair{ModelKind::kSimpl, DecoderKind::kMultiMlp},
                                           std::pair{ModelKind::kSimpl,
                                                     DecoderKind::kAnchorTransformer},
                                           std::pair{ModelKind::kCvae, DecoderKind::kMlp}));

TEST(SceneScores, AreTheSoftmaxOfTheMeanActorLogits) {
  auto model = make(ModelKind::kSimpl, DecoderKind::kMultiMlp, 4);
  model->prepare_inference();
  torch::NoGradGuard no_grad;
  const auto out = model->forward(jp::testing::random_batch({{3, 6}, {2, 5}}, 2));
  // log-probs differ from logits by a per-actor constant, which the softmax removes.
  const auto mean_log = scene_mean(out.probs.log(), out.num_actors);
  EXPECT_LT(jp::testing::max_abs_diff(mean_log.softmax(1), out.scene_probs), 1e-5);
  const auto per_actor = with_scene_probs_per_actor(out);
  EXPECT_LT(jp::testing::max_abs_diff(per_actor.probs.narrow(0, 3, 2),
                                      out.scene_probs.narrow(0, 1, 1).expand({2, 4})),
            0.0 + 1e-7);
}

TEST(MultiMlpDecoder, HeadsHaveSeparateWeights) {
  MultiMlpDecoder decoder(MultiMlpDecoderOptions().d_embed(16).num_modes(4));
  EXPECT_EQ(decoder->heads->size(), 4u);
  std::set<const void*> storages;
  for (const auto& p : decoder->parameters()) storages.insert(p.data_ptr());
  EXPECT_EQ(storages.size(), decoder->parameters().size());  // no parameter is shared
  EncoderOutput enc;
  enc.actors = torch::randn({5, 16});
  enc.num_actors = {5};
  const auto out = decoder->forward(enc);
  // Modes differ although every head reads the same token.
  EXPECT_GT(jp::testing::max_abs_diff(out.trajectories.select(1, 0), out.trajectories.select(1, 1)),
            1e-4);
  // A loss on mode 2 only reaches head 2.
  out.trajectories.select(1, 2).sum().backward();
  for (const auto& item : decoder->named_parameters()) {
    const bool head2 = item.key().rfind("heads.2.", 0) == 0;
    const double g =
        item.value().grad().defined() ? item.value().grad().abs().sum().item<double>() : 0.0;
    if (head2 && item.key().find("cls") == std::string::npos) {
      EXPECT_GT(g, 0.0) << item.key();
    } else if (!head2) {
      EXPECT_EQ(g, 0.0) << item.key();
    }
  }
}

TEST(AnchorTransformerDecoder, ModesAttendToEachOtherButNotToOtherScenes) {
  torch::manual_seed(4);
  AnchorTransformerDecoder decoder(
      AnchorTransformerOptions().d_embed(16).num_modes(4).num_heads(2).d_ffn(32).dropout(0.0));
  prepare_inference(*decoder);
  torch::NoGradGuard no_grad;
  EncoderOutput enc;
  enc.actors = torch::randn({7, 16});
  enc.num_actors = {3, 4};
  const auto base = decoder->forward(enc);
  EXPECT_EQ(base.trajectories.sizes(), torch::IntArrayRef({7, 4, 60, 2}));

  // Changing anchor 0 changes the other modes' outputs (self-attention across modes).
  decoder->anchors[0] += 1.0;
  const auto moved = decoder->forward(enc);
  decoder->anchors[0] -= 1.0;
  for (int64_t k = 1; k < 4; ++k) {
    EXPECT_GT(
        jp::testing::max_abs_diff(moved.trajectories.select(1, k), base.trajectories.select(1, k)),
        1e-5)
        << "mode " << k;
  }
  // Changing an actor of scene 1 changes the other actors of scene 1 (cross-attention) but not
  // scene 0 (up to float rounding of the batched products: a leak would be of order 0.1).
  auto changed = enc;
  changed.actors = enc.actors.clone();
  changed.actors[5] += 2.0;
  const auto other = decoder->forward(changed);
  EXPECT_LT(jp::testing::max_abs_diff(other.trajectories.narrow(0, 0, 3),
                                      base.trajectories.narrow(0, 0, 3)),
            1e-5);
  EXPECT_GT(jp::testing::max_abs_diff(other.trajectories[3], base.trajectories[3]), 1e-3);
}

TEST(SftLayer, CopiesEqualOneCopyAtATime) {
  torch::manual_seed(5);
  SftLayer layer(SftLayerOptions(16, 16).d_ffn(32).n_head(4).dropout(0.0).update_edge(true));
  layer->eval();
  torch::NoGradGuard no_grad;
  const int64_t copies = 3, n = 9;
  const auto node = torch::randn({copies, n, 16});
  const auto edge = torch::randn({1, n, n, 16});
  SftRows rows;
  rows.receivers = 6;
  rows.edge_receivers = 4;
  const auto batched = layer->forward_factorized(node, edge, rows);
  EXPECT_EQ(batched.node.sizes(), torch::IntArrayRef({copies, 6, 16}));
  EXPECT_EQ(batched.edge.sizes(), torch::IntArrayRef({copies, 4, n, 16}));
  for (int64_t c = 0; c < copies; ++c) {
    const auto one = layer->forward_factorized(node[c], edge[0], rows);
    EXPECT_LT(jp::testing::max_abs_diff(batched.node[c], one.node), 1e-5);
    EXPECT_LT(jp::testing::max_abs_diff(batched.edge[c], one.edge), 1e-5);
  }
}

// The CVAE decoder's copies share their first layer's memory GEMM (project_edge): the fused
// layer reading it gives the rows it would compute, for every ISA, partial row blocks and tiles,
// and with the in-place edge update of some rows.
TEST(SftLayer, SharedEdgeProjectionGivesTheSameOutputs) {
  for (auto isa :
       {kernels::KernelIsa::kGeneric, kernels::KernelIsa::kAvx2, kernels::KernelIsa::kAvx512}) {
    if (!kernels::isa_supported(isa)) continue;
    SCOPED_TRACE(kernels::isa_name(isa));
    torch::manual_seed(6);
    SftLayer layer(SftLayerOptions(32, 16).d_ffn(64).n_head(8).dropout(0.0).update_edge(true));
    prepare_inference(*layer, isa);
    torch::NoGradGuard no_grad;
    const int64_t n = 13;
    const auto node = torch::randn({n, 32});
    const auto edge = torch::randn({n, n, 16});
    SftRows rows;
    rows.edge_receivers = 5;
    auto plain_edge = edge.clone(), shared_edge = edge.clone();
    const auto projection = layer->share_across_copies(node, edge, rows, n);  // no shared rows
    ASSERT_EQ(projection.edge_projection.sizes(), torch::IntArrayRef({n, n, 32}));
    EXPECT_FALSE(projection.agg.defined());
    const auto plain = layer->forward_fused_inplace(node, plain_edge, rows, 4);
    const auto shared =
        layer->forward_fused_inplace(node, shared_edge, rows, 4, nullptr, &projection);
    EXPECT_LT(jp::testing::max_abs_diff(plain, shared), 1e-6);
    EXPECT_LT(jp::testing::max_abs_diff(plain_edge, shared_edge), 1e-6);
    EXPECT_GT(jp::testing::max_abs_diff(plain_edge, edge), 1e-3);  // rows were updated
    CopyShared wrong;
    wrong.edge_projection = torch::zeros({n, n, 16});
    EXPECT_THROW(layer->forward_fused_inplace(node, shared_edge, rows, 4, nullptr, &wrong),
                 std::exception);
  }
}

// Copies that differ only in their first `from` node rows (the CVAE decoder's actors) share the
// attention of the receivers >= from over the senders >= from: each copy's layer output with it
// equals the layer computing everything itself, for every ISA, tile sizes that do and do not
// divide `from`, and the edge update of the rows below `from`. A copy whose shared rows differ
// is refused; where sharing does not apply (edges of shared receivers updated, only receivers
// below `from`) nothing but the memory GEMM is shared.
TEST(SftLayer, CopiesShareTheAttentionOverTheirCommonRows) {
  for (auto isa :
       {kernels::KernelIsa::kGeneric, kernels::KernelIsa::kAvx2, kernels::KernelIsa::kAvx512}) {
    if (!kernels::isa_supported(isa)) continue;
    SCOPED_TRACE(kernels::isa_name(isa));
    torch::manual_seed(7);
    SftLayer layer(SftLayerOptions(32, 16).d_ffn(64).n_head(8).dropout(0.0).update_edge(true));
    prepare_inference(*layer, isa);
    torch::NoGradGuard no_grad;
    const int64_t n = 23, from = 5;
    const auto edge = torch::randn({n, n, 16});
    auto node = torch::randn({3, n, 32});
    node.narrow(1, from, n - from).copy_(node[0].narrow(0, from, n - from).expand({3, -1, -1}));
    SftRows rows;
    rows.edge_receivers = from;
    const auto shared = layer->share_across_copies(node[0], edge, rows, from);
    ASSERT_TRUE(shared.agg.defined());
    EXPECT_EQ(shared.agg.sizes(), torch::IntArrayRef({n - from, 8, 32}));
    for (int64_t c = 0; c < 3; ++c) {
      for (int64_t tile : {2, 4, 7, 64}) {
        SCOPED_TRACE(::testing::Message() << "copy " << c << ", tile " << tile);
        auto plain_edge = edge.clone(), shared_edge = edge.clone();
        const auto plain = layer->forward_fused_inplace(node[c], plain_edge, rows, tile);
        const auto with =
            layer->forward_fused_inplace(node[c], shared_edge, rows, tile, nullptr, &shared);
        EXPECT_LT(jp::testing::max_abs_diff(plain, with), 1e-5);
        EXPECT_EQ(jp::testing::max_abs_diff(plain_edge, shared_edge), 0.0);
      }
    }
    // The copies do differ in the shared receivers' outputs (their actor senders differ).
    auto e0 = edge.clone(), e1 = edge.clone();
    EXPECT_GT(jp::testing::max_abs_diff(
                  layer->forward_fused_inplace(node[0], e0, rows, 4, nullptr, &shared)[n - 1],
                  layer->forward_fused_inplace(node[1], e1, rows, 4, nullptr, &shared)[n - 1]),
              1e-4);
    // A lane row that is not the shared one is refused.
    auto other = node[1].clone();
    other[n - 1] += 1.0;
    auto e2 = edge.clone();
    EXPECT_THROW(layer->forward_fused_inplace(other, e2, rows, 4, nullptr, &shared),
                 std::exception);
    // Not shared: the edges of receivers >= from updated here, or no receiver >= from.
    SftRows all_edges;
    EXPECT_FALSE(layer->share_across_copies(node[0], edge, all_edges, from).agg.defined());
    SftRows actors_only;
    actors_only.receivers = from;
    EXPECT_FALSE(layer->share_across_copies(node[0], edge, actors_only, from).agg.defined());
    EXPECT_THROW(layer->forward_fused_inplace(node[0], e2, all_edges, 4, nullptr, &shared),
                 std::exception);
  }
}

TEST(Cvae, GaussianKlMatchesTheClosedForm) {
  // One dimension: KL(N(1, 4) || N(0, 1)) = 1/2 (log 1 - log 4 + (4 + 1) / 1 - 1) = 2 - log 2.
  LatentGaussian q{torch::tensor({{1.0f}}), torch::tensor({{std::log(4.0f)}})};
  LatentGaussian p{torch::tensor({{0.0f}}), torch::tensor({{0.0f}})};
  EXPECT_NEAR(gaussian_kl(q, p).item<double>(), 2.0 - std::log(2.0), 1e-6);
  // Summed over dimensions, zero for equal distributions, never negative.
  torch::manual_seed(1);
  LatentGaussian a{torch::randn({50, 8}), torch::randn({50, 8})};
  LatentGaussian b{torch::randn({50, 8}), torch::randn({50, 8})};
  EXPECT_GE(gaussian_kl(a, b).min().item<double>(), 0.0);
  EXPECT_LT(gaussian_kl(a, a).abs().max().item<double>(), 1e-5);
}

TEST(Cvae, FutureFeaturesMaskMissingSteps) {
  auto pos = torch::tensor({{{1.0f, 0.0f}, {2.0f, 0.5f}, {3.0f, 1.0f}}});
  auto has = torch::tensor({{true, false, true}});
  const auto f = future_features(pos, has);  // [1, 5, 3]
  EXPECT_EQ(f.sizes(), torch::IntArrayRef({1, kFutureChannels, 3}));
  EXPECT_FLOAT_EQ(f[0][0][0].item<float>(), 1.0f);  // x
  EXPECT_FLOAT_EQ(f[0][2][0].item<float>(), 1.0f);  // dx from the origin
  EXPECT_FLOAT_EQ(f[0][0][1].item<float>(), 0.0f);  // missing step zeroed
  EXPECT_FLOAT_EQ(f[0][2][2].item<float>(), 0.0f);  // dx after a missing step
  EXPECT_FLOAT_EQ(f[0][4][1].item<float>(), 0.0f);  // valid flag
  EXPECT_FLOAT_EQ(f[0][4][2].item<float>(), 1.0f);
}

TEST(Cvae, GradientsReachPriorAndPosteriorThroughTheReparameterisation) {
  auto model = make(ModelKind::kCvae, DecoderKind::kMlp);
  model->train();
  const auto batch = jp::testing::random_batch({{4, 8}, {2, 5}}, 6);
  const auto targets = make_targets(batch);
  ForwardOptions options;
  options.targets = &targets;
  const auto out = model->forward(batch, options);
  ASSERT_TRUE(out.kl.defined());
  EXPECT_EQ(out.kl.sizes(), torch::IntArrayRef({6}));
  EXPECT_EQ(out.trajectories.sizes(), torch::IntArrayRef({6, 1, 60, 2}));
  // Regression alone reaches the posterior (through the sample) but not the prior; the KL
  // reaches both.
  out.trajectories.sum().backward({}, /*retain_graph=*/true);
  auto grad_of = [&](const std::string& prefix) {
    double g = 0;
    for (const auto& item : model->named_parameters()) {
      if (item.key().rfind(prefix, 0) == 0 && item.value().grad().defined()) {
        g += item.value().grad().abs().sum().item<double>();
      }
    }
    return g;
  };
  EXPECT_GT(grad_of("post_head."), 0.0);
  EXPECT_GT(grad_of("future_net."), 0.0);
  EXPECT_EQ(grad_of("prior_head."), 0.0);
  model->zero_grad();
  out.kl.sum().backward();
  EXPECT_GT(grad_of("prior_head."), 0.0);
  EXPECT_GT(grad_of("prior_sft."), 0.0);
  EXPECT_GT(grad_of("post_head."), 0.0);
}

TEST(Cvae, MeanFirstMakesWorldOneDeterministicAndKIsFree) {
  auto model = make(ModelKind::kCvae, DecoderKind::kMlp);
  model->prepare_inference();
  torch::NoGradGuard no_grad;
  const auto batch = jp::testing::random_batch({{3, 6}, {2, 4}}, 8);
  ForwardOptions opts;
  opts.num_samples = 4;
  opts.mean_first = true;
  torch::manual_seed(1);
  const auto a = model->forward(batch, opts);
  torch::manual_seed(2);
  const auto b = model->forward(batch, opts);
  EXPECT_EQ(jp::testing::max_abs_diff(a.trajectories.select(1, 0), b.trajectories.select(1, 0)),
            0.0);
  EXPECT_GT(jp::testing::max_abs_diff(a.trajectories.select(1, 1), b.trajectories.select(1, 1)),
            1e-6);
  opts.mean_first = false;
  torch::manual_seed(1);
  const auto c = model->forward(batch, opts);
  EXPECT_GT(jp::testing::max_abs_diff(a.trajectories.select(1, 0), c.trajectories.select(1, 0)),
            1e-6);
  for (const int64_t k : {1, 2, 10}) {
    ForwardOptions any;
    any.num_samples = k;
    const auto out = model->forward(batch, any);
    EXPECT_EQ(out.trajectories.sizes(), torch::IntArrayRef({5, k, 60, 2}));
    EXPECT_EQ(out.scene_probs.sizes(), torch::IntArrayRef({2, k}));
    // Within 1e-4 of uniform, strictly decreasing from world 1, summing to 1, the same for every
    // actor and scene (av2's loader sorts worlds by probability: no ties to break unstably).
    const auto p = out.scene_probs.to(torch::kFloat64);
    EXPECT_NEAR(p[0][0].item<double>(), 1.0 / static_cast<double>(k), 1e-4);
    EXPECT_NEAR(p.sum(1).max().item<double>(), 1.0, 1e-6);
    EXPECT_NEAR(p.sum(1).min().item<double>(), 1.0, 1e-6);
    for (int64_t i = 1; i < k; ++i) {
      EXPECT_LT(p[0][i].item<double>(), p[0][i - 1].item<double>()) << k << " " << i;
    }
    EXPECT_EQ(jp::testing::max_abs_diff(out.probs, out.scene_probs[0].expand({5, k})), 0.0);
    EXPECT_EQ(jp::testing::max_abs_diff(out.scene_probs[1], out.scene_probs[0]), 0.0);
  }
  // The batched decoding of K copies equals decoding each sample alone: world 1 of K = 5 (the
  // mean) equals the mean-only decoding with K = 1.
  ForwardOptions five, one;
  five.num_samples = 5;
  one.num_samples = 1;
  const auto many = model->forward(batch, five);
  const auto single = model->forward(batch, one);
  EXPECT_LT(
      jp::testing::max_abs_diff(many.trajectories.select(1, 0), single.trajectories.select(1, 0)),
      1e-5);
}

// A small CVAE prepared for the CPU kernels, with two SFT layers per stack (the first updates the
// edges in place).
// heads = 8: the fused attention kernels, with the decoder copies' shared lane attention
// (SftLayerImpl::share_across_copies); other head counts take ATen's attention.
auto prepared_small_cvae(int64_t heads) {
  ModelConfig spec = small_config();
  spec.kind = ModelKind::kCvae;
  spec.n_scene_head = heads;
  spec.latent_dim = 8;
  spec.cvae_sft_layers = 2;
  torch::manual_seed(3);
  auto model = make_model(spec);
  model->prepare_inference();
  return model;
}

// Its K = 6 forward on two random scenes, on one SFT path, with the same latent samples each call.
ModelOutput small_cvae_forward(MotionModelImpl& model, FusionPath path) {
  torch::NoGradGuard no_grad;
  const auto batch = jp::testing::random_batch({{3, 6}, {5, 9}}, 8);
  ForwardOptions opts;
  opts.num_samples = 6;
  model.set_fusion_path(path);
  torch::manual_seed(4);
  return model.forward(batch, opts);
}

// CPU inference through the fused kernels (each copy in turn) equals the factorised ATen maths
// with a copy dimension, for the prior and the decoder, with several scenes and samples.
TEST(Cvae, FusedInferenceEqualsTheBatchedFactorisedMaths) {
  for (int64_t heads : {4, 8}) {
    SCOPED_TRACE(::testing::Message() << heads << " heads");
    auto model = prepared_small_cvae(heads);
    const auto factorised = small_cvae_forward(*model, FusionPath::kFactorized);
    const auto fused = small_cvae_forward(*model, FusionPath::kFused);
    EXPECT_EQ(fused.trajectories.sizes(), factorised.trajectories.sizes());
    EXPECT_LT(jp::testing::max_abs_diff(fused.trajectories, factorised.trajectories), 1e-4);
    EXPECT_LT(jp::testing::max_abs_diff(fused.control_points, factorised.control_points), 1e-4);
    // Different samples really are decoded differently on both paths.
    EXPECT_GT(
        jp::testing::max_abs_diff(fused.trajectories.select(1, 1), fused.trajectories.select(1, 2)),
        1e-4);
  }
}

// At two threads the decoder's copies are shared out whole, one thread per copy
// (parallel_dynamic): every copy gives the numbers of the one-thread run, and the copies come back
// in their order.
TEST(Cvae, FusedInferenceIsTheSameAtOneAndTwoThreads) {
  for (int64_t heads : {4, 8}) {
    SCOPED_TRACE(::testing::Message() << heads << " heads");
    auto model = prepared_small_cvae(heads);
    const auto one = small_cvae_forward(*model, FusionPath::kFused);
    jp::models::set_num_threads(2);
    for (int rep = 0; rep < 3; ++rep) {
      const auto two = small_cvae_forward(*model, FusionPath::kFused);
      EXPECT_TRUE(torch::equal(one.trajectories, two.trajectories)) << rep;
      EXPECT_TRUE(torch::equal(one.scene_probs, two.scene_probs)) << rep;
    }
    jp::models::set_num_threads(1);
  }
}

// Training on the CPU: the posterior's copy (and the prior) through the fused training path gives
// the factorised ATen path's loss terms and gradients, for every parameter of the CVAE.
TEST(Cvae, FusedTrainingPathEqualsTheFactorisedGradients) {
  ModelConfig spec = small_config();  // dropout 0: deterministic in train mode
  spec.kind = ModelKind::kCvae;
  // 8 heads: the fused training path's kernels (other head counts run the ATen maths).
  spec.n_scene_head = 8;
  spec.latent_dim = 8;
  spec.cvae_sft_layers = 2;
  const auto batch = jp::testing::random_batch({{3, 6}, {5, 9}}, 8);
  const auto targets = make_targets(batch);
  std::vector<std::map<std::string, torch::Tensor>> grads;
  for (const auto path : {FusionPath::kFactorized, FusionPath::kFused}) {
    torch::manual_seed(3);
    auto model = make_model(spec);
    model->train();
    model->set_fusion_path(path);
    ForwardOptions opts;
    opts.targets = &targets;
    torch::manual_seed(4);  // the reparameterisation's sample
    const auto out = model->forward(batch, opts);
    (out.trajectories.square().mean() + out.kl.mean()).backward();
    std::map<std::string, torch::Tensor> g;
    for (const auto& p : model->named_parameters()) {
      if (p.value().grad().defined()) g[p.key()] = p.value().grad().clone();
    }
    grads.push_back(std::move(g));
  }
  ASSERT_EQ(grads[0].size(), grads[1].size());
  for (const auto& [name, g] : grads[0]) {
    const double scale = std::max(1e-6, g.norm().item<double>());
    EXPECT_LT((grads[1].at(name) - g).norm().item<double>() / scale, 1e-5) << name;
  }
}

TEST(ModelFactory, NamesRoundTripAndUnknownNamesFail) {
  for (const auto* name : {"mlp", "multi_mlp", "anchor"}) {
    EXPECT_EQ(to_string(*parse_decoder_kind(name)), std::string(name));
  }
  EXPECT_EQ(to_string(*parse_model_kind("cvae")), std::string("cvae"));
  EXPECT_FALSE(parse_decoder_kind("transformer"));
  EXPECT_FALSE(parse_model_kind("vae"));
  ModelConfig bad = small_config();
  bad.n_scene_head = 5;
  EXPECT_THROW(make_model(bad), ContractError);
  ModelConfig cvae_with_decoder = small_config();
  cvae_with_decoder.kind = ModelKind::kCvae;
  cvae_with_decoder.decoder = DecoderKind::kAnchorTransformer;
  EXPECT_THROW(make_model(cvae_with_decoder), ContractError);
}

}  // namespace
}  // namespace jp::models

namespace jp::models {
namespace {

// The whole CVAE path (encoder, posterior, reparameterised sample, batched decoder) learns: an
// L1 fit of one random batch through its posterior falls by a large factor.
TEST(Cvae, LearnsAFixedBatch) {
  auto model = make(ModelKind::kCvae, DecoderKind::kMlp);
  model->train();
  const auto batch = jp::testing::random_batch({{4, 8}, {3, 5}}, 9);
  const auto targets = make_targets(batch);
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(1e-2));
  ForwardOptions options;
  options.targets = &targets;
  double first = 0, last = 0;
  for (int step = 0; step < 60; ++step) {
    const auto out = model->forward(batch, options);
    const auto loss =
        (out.trajectories - targets.pos_fut.unsqueeze(1)).abs().mean() + 0.05 * out.kl.mean();
    if (step == 0) first = loss.item<double>();
    last = loss.item<double>();
    adam.zero_grad();
    loss.backward();
    adam.step();
  }
  EXPECT_LT(last, first / 3);
}

}  // namespace
}  // namespace jp::models
