// The SFT training path (layers/sft_train.h): the pair function's outputs and gradients against
// the same maths in ATen with autograd, and SftLayer::forward_fused_train against
// forward_factorized (outputs and every gradient) and against the reference's dropout semantics.
#include "jp/models/layers/sft_train.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

#include "jp/models/layers/sft_layer.h"

namespace jp::models {
namespace {

double rel_error(const torch::Tensor& got, const torch::Tensor& want) {
  const double scale = want.norm().item<double>();
  const double diff = (got - want).norm().item<double>();
  return scale > 0 ? diff / scale : diff;
}

struct PairCase {
  int64_t rows, n, dm, de, heads, edge_rows;
  bool mask;
};

std::string name(const PairCase& c) {
  return "R " + std::to_string(c.rows) + " N " + std::to_string(c.n) + " D " +
         std::to_string(c.dm) + "/" + std::to_string(c.de) + " H " + std::to_string(c.heads) +
         " edge rows " + std::to_string(c.edge_rows) + (c.mask ? " mask" : "");
}

// The pair maths of sft_train.h written with ATen ops (autograd does the backward).
SftPairOutput aten_pair(const torch::Tensor& edge, const torch::Tensor& recv,
                        const torch::Tensor& send, const torch::Tensor& qk,
                        const torch::Tensor& mask, const SftPairWeights& w, int64_t edge_rows) {
  namespace F = torch::nn::functional;
  const int64_t dm = recv.size(1);
  const int64_t de = edge.size(2);
  auto pre = at::matmul(edge, w.w_mem.t()) + recv.unsqueeze(1) + send.unsqueeze(0);
  auto mem = at::layer_norm(pre, {dm}, w.mem_gamma, w.mem_beta, w.eps).relu();
  SftPairOutput out;
  if (edge_rows > 0) {
    auto m = mem.narrow(0, 0, edge_rows);
    auto g = at::layer_norm(at::linear(m, w.w_edge, w.edge_bias), {de}, w.g_gamma, w.g_beta, w.eps)
                 .relu();
    out.edge = at::layer_norm(edge.narrow(0, 0, edge_rows) + g, {de}, w.e_gamma, w.e_beta, w.eps);
  }
  auto probs = at::bmm(qk, mem.transpose(1, 2)).softmax(-1);
  if (mask.defined()) {
    probs = probs * mask;
    out.weight_sum = probs.sum(-1);
  }
  out.agg = at::bmm(probs, mem);
  return out;
}

struct PairInputs {
  torch::Tensor edge, recv, send, qk, mask;
  torch::Tensor w_mem_base;  // w.w_mem is a column slice of it
  SftPairWeights w;
  std::vector<torch::Tensor> leaves() const {
    std::vector<torch::Tensor> v = {edge, recv, send, qk, w_mem_base, w.mem_gamma, w.mem_beta};
    if (w.w_edge.defined()) {
      for (const auto& t : {w.w_edge, w.edge_bias, w.g_gamma, w.g_beta, w.e_gamma, w.e_beta}) {
        v.push_back(t);
      }
    }
    return v;
  }
};

PairInputs make_inputs(const PairCase& c, uint64_t seed) {
  torch::manual_seed(seed);
  auto leaf = [](torch::Tensor t) { return t.requires_grad_(true); };
  PairInputs in;
  in.edge = leaf(torch::randn({c.rows, c.n, c.de}));
  in.recv = leaf(torch::randn({c.rows, c.dm}));
  in.send = leaf(torch::randn({c.n, c.dm}));
  in.qk = leaf(torch::randn({c.rows, c.heads, c.dm}) * 0.3);
  if (c.mask) in.mask = (torch::rand({c.rows, c.heads, c.n}) > 0.3).to(torch::kFloat) / 0.7;
  // A weight slice with a row stride wider than its columns, as SftLayer passes W_e.
  in.w_mem_base =
      leaf(torch::randn({c.dm, c.de + 2 * c.dm}) / std::sqrt(static_cast<double>(c.de)));
  in.w.w_mem = in.w_mem_base.narrow(1, 0, c.de);
  in.w.mem_gamma = leaf(1 + 0.2 * torch::randn({c.dm}));
  in.w.mem_beta = leaf(0.2 * torch::randn({c.dm}));
  if (c.edge_rows > 0) {
    in.w.w_edge = leaf(torch::randn({c.de, c.dm}) / std::sqrt(static_cast<double>(c.dm)));
    in.w.edge_bias = leaf(0.1 * torch::randn({c.de}));
    in.w.g_gamma = leaf(1 + 0.2 * torch::randn({c.de}));
    in.w.g_beta = leaf(0.2 * torch::randn({c.de}));
    in.w.e_gamma = leaf(1 + 0.2 * torch::randn({c.de}));
    in.w.e_beta = leaf(0.2 * torch::randn({c.de}));
  }
  return in;
}

// Outputs and the gradients of a random linear function of them, for one implementation.
struct PairRun {
  SftPairOutput out;
  std::vector<torch::Tensor> grads;
};

template <typename Impl>
PairRun run_pair(const PairCase& c, Impl impl) {
  auto in = make_inputs(c, 5);
  PairRun r;
  r.out = impl(in.edge, in.recv, in.send, in.qk, in.mask, in.w, c.edge_rows);
  torch::manual_seed(99);
  auto loss = (r.out.agg * torch::randn_like(r.out.agg)).sum();
  if (r.out.weight_sum.defined()) {
    loss = loss + (r.out.weight_sum * torch::randn_like(r.out.weight_sum)).sum();
  }
  if (r.out.edge.defined()) loss = loss + (r.out.edge * torch::randn_like(r.out.edge)).sum();
  loss.backward();
  for (const auto& t : in.leaves()) {
    r.grads.push_back(t.grad().defined() ? t.grad().clone() : torch::zeros_like(t));
  }
  return r;
}

TEST(SftTrainTest, PairFunctionEqualsItsATenMathsInOutputsAndGradients) {
  const std::vector<PairCase> cases = {
      {37, 37, 32, 32, 8, 37, true},    // all rows, dropout mask, N not a tile multiple
      {37, 37, 32, 32, 8, 37, false},   // no mask
      {11, 37, 32, 16, 8, 5, true},     // trimmed receivers, fewer edge rows, D != D_e
      {11, 37, 32, 32, 8, 0, false},    // a last layer: no edge update
      {80, 80, 128, 128, 8, 80, true},  // SIMPL's width at 16 / 64 tokens
  };
  for (const auto& c : cases) {
    const auto ours = run_pair(c, sft_pair_train);
    const auto want = run_pair(c, aten_pair);
    EXPECT_LT(rel_error(ours.out.agg, want.out.agg), 1e-6) << name(c);
    if (c.mask) {
      EXPECT_LT(rel_error(ours.out.weight_sum, want.out.weight_sum), 1e-6) << name(c);
    }
    EXPECT_EQ(ours.out.weight_sum.defined(), c.mask) << name(c);
    EXPECT_EQ(ours.out.edge.defined(), c.edge_rows > 0) << name(c);
    if (c.edge_rows > 0) {
      EXPECT_LT(rel_error(ours.out.edge, want.out.edge), 1e-6) << name(c);
    }
    ASSERT_EQ(ours.grads.size(), want.grads.size());
    for (size_t k = 0; k < ours.grads.size(); ++k) {
      EXPECT_LT(rel_error(ours.grads[k], want.grads[k]), 1e-5) << name(c) << ", input " << k;
    }
  }
}

TEST(SftTrainTest, PairFunctionDoesNotDependOnTheThreadCount) {
  const PairCase c{80, 80, 128, 128, 8, 80, true};
  const int before = at::get_num_threads();
  at::set_num_threads(1);
  const auto one = run_pair(c, sft_pair_train);
  at::set_num_threads(2);
  const auto two = run_pair(c, sft_pair_train);
  at::set_num_threads(before);
  EXPECT_TRUE(torch::equal(one.out.agg, two.out.agg));
  EXPECT_TRUE(torch::equal(one.out.edge, two.out.edge));
  for (size_t k = 0; k < one.grads.size(); ++k) {
    // Per-chunk sums of the weight and norm-parameter gradients and of d_send are added in
    // another grouping at two threads: float32 rounding of sums over 6,400 pairs, measured at
    // 1.0e-6 to 1.4e-6 relative; the fast path's tolerance against ATen is 1e-5.
    EXPECT_LT(rel_error(two.grads[k], one.grads[k]), 1e-5) << "input " << k;
  }
}

TEST(SftTrainTest, RpeEmbeddingEqualsTheModulesATenMathsInOutputAndGradients) {
  for (const int64_t n : {1, 23, 80}) {
    torch::manual_seed(n);
    auto proj = torch::nn::Sequential(torch::nn::Linear(5, 32),
                                      torch::nn::LayerNorm(torch::nn::LayerNormOptions({32})),
                                      torch::nn::ReLU());
    {
      torch::NoGradGuard no_grad;
      for (auto& p : proj->parameters()) p.add_(torch::randn_like(p) * 0.2);
    }
    const auto rpe = torch::rand({5, n, n}) * 2 - 1;
    auto* lin = proj[0]->as<torch::nn::Linear>();
    auto* ln = proj[1]->as<torch::nn::LayerNorm>();
    std::vector<torch::Tensor> outs, grads;
    for (const bool fused : {false, true}) {
      proj->zero_grad();
      auto e = fused
                   ? rpe_embedding_train(rpe, {lin->weight, lin->bias, ln->weight, ln->bias, 1e-5})
                   : proj->forward(rpe.permute({2, 1, 0}));
      torch::manual_seed(7);
      (e * torch::randn_like(e)).sum().backward();
      outs.push_back(e.detach());
      for (const auto& p : proj->parameters()) grads.push_back(p.grad().clone());
    }
    EXPECT_LT(rel_error(outs[1], outs[0]), 1e-6) << "N " << n;
    const size_t params = grads.size() / 2;
    for (size_t k = 0; k < params; ++k) {
      EXPECT_LT(rel_error(grads[params + k], grads[k]), 1e-5) << "N " << n << ", parameter " << k;
    }
  }
}

// Node output, edge output and every gradient (parameters, node, edge) of one layer call.
struct LayerRun {
  torch::Tensor node, edge;
  std::map<std::string, torch::Tensor> grads;
};

LayerRun run_layer(SftLayer& layer, bool fused, SftRows rows, int64_t n, uint64_t seed) {
  torch::manual_seed(seed);
  const auto dm = layer->options().d_model();
  const auto de = layer->options().d_edge();
  auto node = torch::randn({n, dm}).requires_grad_(true);
  auto edge = torch::randn({n, n, de}).requires_grad_(true);
  layer->zero_grad();
  torch::manual_seed(seed + 1);
  auto out = fused ? layer->forward_fused_train(node, edge, rows)
                   : layer->forward_factorized(node, edge, rows);
  torch::manual_seed(seed + 2);
  auto loss = (out.node * torch::randn_like(out.node)).sum();
  if (layer->options().update_edge()) loss = loss + (out.edge * torch::randn_like(out.edge)).sum();
  loss.backward();
  LayerRun r{out.node.detach(), out.edge.detach(), {}};
  for (const auto& p : layer->named_parameters()) {
    if (p.value().grad().defined()) r.grads[p.key()] = p.value().grad().clone();
  }
  r.grads["(node)"] = node.grad().clone();
  r.grads["(edge)"] = edge.grad().clone();
  return r;
}

TEST(SftTrainTest, FusedTrainingPathEqualsTheFactorizedPath) {
  struct Case {
    bool update_edge;
    SftRows rows;
  };
  for (const auto& c :
       {Case{true, {}}, Case{true, {12, 7}}, Case{false, {}}, Case{false, {9, -1}}}) {
    torch::manual_seed(3);
    // Dropout 0 in train mode: both paths are deterministic and must agree.
    SftLayer layer(
        SftLayerOptions(64, 32).d_ffn(128).n_head(8).dropout(0.0).update_edge(c.update_edge));
    {
      torch::NoGradGuard no_grad;
      for (auto& p : layer->parameters()) p.add_(torch::randn_like(p) * 0.05);
    }
    layer->train();
    const auto fused = run_layer(layer, true, c.rows, 29, 17);
    const auto fact = run_layer(layer, false, c.rows, 29, 17);
    const std::string what = std::string(c.update_edge ? "edge update" : "no edge update") +
                             ", rows " + std::to_string(c.rows.receivers) + "/" +
                             std::to_string(c.rows.edge_receivers);
    EXPECT_LT(rel_error(fused.node, fact.node), 1e-6) << what;
    EXPECT_LT(rel_error(fused.edge, fact.edge), 1e-6) << what;
    ASSERT_EQ(fused.grads.size(), fact.grads.size()) << what;
    for (const auto& [key, g] : fact.grads) {
      EXPECT_LT(rel_error(fused.grads.at(key), g), 1e-5) << what << ", " << key;
    }
  }
}

TEST(SftTrainTest, FusedTrainingPathHasTheReferenceDropoutSemantics) {
  // The keep mask is drawn on a tensor of the attention weights' shape before dropout2 and the
  // FFN's, as nn.MultiheadAttention + SftLayer do: seeded train-mode outputs equal the reference.
  torch::manual_seed(8);
  SftLayer layer(SftLayerOptions(128, 128).n_head(8).dropout(0.3));
  layer->train();
  const auto node = torch::randn({9, 128});
  const auto edge = torch::randn({9, 9, 128});
  torch::manual_seed(123);
  const auto ref = layer->forward_reference(node, edge);
  torch::manual_seed(123);
  const auto fused = layer->forward_fused_train(node, edge);
  EXPECT_LT((ref.node - fused.node).abs().max().item<double>(), 2e-5);
  EXPECT_LT((ref.edge - fused.edge).abs().max().item<double>(), 2e-5);
  torch::manual_seed(124);
  EXPECT_GT((ref.node - layer->forward_fused_train(node, edge).node).abs().max().item<double>(),
            1e-3);
}

}  // namespace
}  // namespace jp::models
