#include "jp/models/layers/sft_layer.h"

#include <ATen/ATen.h>
#include <torch/nn/modules/activation.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "jp/core/check.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/layers/sft_train.h"
#include "jp/models/parallel.h"

namespace jp::models {

namespace {

constexpr double kNormEps = 1e-5;
// Pair rows per tile of the fused path: ~192 KiB of memory rows, so that the memory tile, the
// edge-GEMM tile and the edge tile stay in a 1 MiB L2 together.
constexpr int64_t kTileBytes = 192 * 1024;

torch::nn::LayerNorm make_layer_norm(int64_t dim) {
  return torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim}).eps(kNormEps));
}

const float* fptr(const torch::Tensor& t) { return t.data_ptr<float>(); }

// The first `rows` rows of `t` along `dim`; `t` itself when that is all of it. Under autograd a
// narrow() is never free: its backward zero-fills a tensor of the full size and copies the
// gradient into it (measured: a sixth of a training step's backward at N = 80).
torch::Tensor leading(const torch::Tensor& t, int64_t dim, int64_t rows) {
  return rows == t.size(dim) ? t : t.narrow(dim, 0, rows);
}

}  // namespace

SftLayerImpl::SftLayerImpl(const SftLayerOptions& options) : options_(options) {
  const int64_t dm = options.d_model();
  const int64_t de = options.d_edge();
  JP_CHECK(options.n_head() > 0 && dm % options.n_head() == 0, "SftLayer: d_model ", dm,
           " not divisible by n_head ", options.n_head());
  // Registration order = the reference state_dict order (simpl-spec §3).
  memory_linear_ = PackedLinear(dm + dm + de, dm);
  memory_norm_ = make_layer_norm(dm);
  proj_memory_ = register_module(
      "proj_memory", torch::nn::Sequential(memory_linear_, memory_norm_, torch::nn::ReLU()));
  if (options.update_edge()) {
    edge_linear_ = PackedLinear(dm, de);
    edge_norm_ = make_layer_norm(de);
    proj_edge_ = register_module(
        "proj_edge", torch::nn::Sequential(edge_linear_, edge_norm_, torch::nn::ReLU()));
    norm_edge_ = register_module("norm_edge", make_layer_norm(de));
  }
  multihead_attn_ = register_module(
      "multihead_attn",
      MultiheadAttention(
          MultiheadAttentionOptions(dm, options.n_head()).dropout(options.dropout())));
  linear1_ = register_module("linear1", PackedLinear(dm, options.d_ffn()));
  dropout_ = register_module("dropout", torch::nn::Dropout(options.dropout()));
  linear2_ = register_module("linear2", PackedLinear(options.d_ffn(), dm));
  norm2_ = register_module("norm2", make_layer_norm(dm));
  norm3_ = register_module("norm3", make_layer_norm(dm));
  dropout2_ = register_module("dropout2", torch::nn::Dropout(options.dropout()));
  dropout3_ = register_module("dropout3", torch::nn::Dropout(options.dropout()));
}

SftLayerOutput SftLayerImpl::forward(const torch::Tensor& node, const torch::Tensor& edge,
                                     FusionPath path, SftRows rows) {
  if (path == FusionPath::kReference) {
    JP_CHECK(rows.receivers < 0 && rows.edge_receivers < 0,
             "SftLayer: the reference path computes all receivers");
    return forward_reference(node, edge);
  }
  if (path == FusionPath::kFused) return forward_fused_train(node, edge, rows);
  return forward_factorized(node, edge, rows);
}

torch::Tensor SftLayerImpl::finish(const torch::Tensor& node_rows, const torch::Tensor& attn_out) {
  auto x = norm2_(node_rows + dropout2_(attn_out));
  auto ff = linear2_(dropout_(linear1_(x).relu()));
  return norm3_(x + dropout3_(ff));
}

torch::Tensor SftLayerImpl::memory_reference(const torch::Tensor& node, const torch::Tensor& edge) {
  const int64_t n = node.size(0);
  const int64_t dm = node.size(1);
  auto edge_sr = edge.transpose(0, 1);                // [N(i), N(j), D_e], E[i, j]
  auto src_x = node.unsqueeze(0).expand({n, n, dm});  // src_x[i, j] = node[j] (receiver)
  auto tar_x = node.unsqueeze(1).expand({n, n, dm});  // tar_x[i, j] = node[i] (sender)
  auto memory = proj_memory_->forward(torch::cat({edge_sr, src_x, tar_x}, /*dim=*/-1));
  return memory.transpose(0, 1);  // receiver-major view
}

SftLayerOutput SftLayerImpl::forward_reference(const torch::Tensor& node,
                                               const torch::Tensor& edge) {
  JP_CHECK(node.dim() == 2 && edge.dim() == 3 && edge.size(0) == node.size(0) &&
               edge.size(1) == node.size(0),
           "SftLayer: node [N, D] and edge [N, N, D_e] expected");
  // Sender-major tensors exactly as in the reference: memory[i, j], E[i, j].
  auto edge_sr = edge.transpose(0, 1);
  auto memory = memory_reference(node, edge).transpose(0, 1);
  SftLayerOutput out;
  if (options_.update_edge()) {
    out.edge = norm_edge_(edge_sr + proj_edge_->forward(memory)).transpose(0, 1);
  } else {
    out.edge = edge;
  }
  // query [1, N(batch j), D]; key = value = memory [S = N(i), batch = N(j), D].
  auto attn = multihead_attn_(node.unsqueeze(0), memory, memory).squeeze(0);
  out.node = finish(node, attn);
  return out;
}

torch::Tensor SftLayerImpl::query_weight() const {
  return multihead_attn_->in_proj_weight.narrow(0, 0, options_.d_model());
}

torch::Tensor SftLayerImpl::memory_weight(int64_t block) const {
  const int64_t de = options_.d_edge(), dm = options_.d_model();
  const auto& w = memory_linear_->weight;  // [D, D_e + 2D], columns [edge | x_j | x_i]
  return block == 0 ? w.narrow(1, 0, de) : w.narrow(1, de + (block - 1) * dm, dm);
}

torch::Tensor SftLayerImpl::folded_query(const torch::Tensor& node_rows) {
  const int64_t dm = options_.d_model();
  const int64_t heads = options_.n_head();
  const int64_t hd = dm / heads;
  const auto w_q = query_weight();
  auto q = packed_linear(node_rows, w_q, multihead_attn_->in_proj_bias.narrow(0, 0, dm),
                         packs_.find(w_q)) /
           std::sqrt(static_cast<double>(hd));  // [..., R, D]
  const int64_t m = q.numel() / dm;
  auto w_k = multihead_attn_->in_proj_weight.narrow(0, dm, dm).reshape({heads, hd, dm});
  auto qk = at::bmm(q.reshape({m, heads, hd}).transpose(0, 1), w_k);  // [H, M, D]
  auto sizes = node_rows.sizes().vec();
  sizes.back() = heads;
  sizes.push_back(dm);
  return qk.transpose(0, 1).reshape(sizes);  // [..., R, H, D]
}

torch::Tensor SftLayerImpl::attention_output(const torch::Tensor& agg,
                                             const torch::Tensor& weight_sum) {
  const int64_t dm = options_.d_model();
  const int64_t heads = options_.n_head();
  const int64_t hd = dm / heads;
  const int64_t m = agg.numel() / (heads * dm);
  const auto& w = multihead_attn_->in_proj_weight;
  const auto& b = multihead_attn_->in_proj_bias;
  auto w_v = w.narrow(0, 2 * dm, dm).reshape({heads, hd, dm});                         // [H, hd, D]
  auto o = at::bmm(agg.reshape({m, heads, dm}).transpose(0, 1), w_v.transpose(1, 2));  // [H, M, hd]
  auto b_v = b.narrow(0, 2 * dm, dm).view({heads, 1, hd});
  // sum_i a_ij (W_v m + b_v) = W_v (sum_i a_ij m) + b_v sum_i a_ij; the weights sum to one
  // unless dropout removed some of them.
  o = weight_sum.defined() ? o + b_v * weight_sum.reshape({m, heads}).transpose(0, 1).unsqueeze(-1)
                           : o + b_v;
  auto sizes = agg.sizes().vec();
  sizes.pop_back();
  sizes.back() = dm;  // [..., R, D]
  return multihead_attn_->out_proj(o.transpose(0, 1).reshape(sizes));
}

SftLayerOutput SftLayerImpl::forward_factorized(const torch::Tensor& node,
                                                const torch::Tensor& edge, SftRows rows) {
  const int64_t dm = options_.d_model();
  const int64_t de = options_.d_edge();
  JP_CHECK((node.dim() == 2 || node.dim() == 3) && node.size(-1) == dm,
           "SftLayer: node must be [N, ", dm, "] or [C, N, ", dm, "], got ", node.sizes());
  const bool copies = node.dim() == 3;
  const int64_t c = copies ? node.size(0) : 1;
  const int64_t n = node.size(-2);
  const int64_t recv_rows = rows.receivers < 0 ? n : rows.receivers;
  const int64_t edge_rows =
      options_.update_edge() ? (rows.edge_receivers < 0 ? recv_rows : rows.edge_receivers) : 0;
  JP_CHECK(recv_rows >= 1 && recv_rows <= n && edge_rows <= recv_rows,
           "SftLayer: bad receiver rows ", recv_rows, "/", edge_rows, " for N = ", n);
  if (copies) {
    JP_CHECK(edge.dim() == 4 && (edge.size(0) == c || edge.size(0) == 1) &&
                 edge.size(1) >= recv_rows && edge.size(2) == n && edge.size(3) == de,
             "SftLayer: edge must be [", c, " or 1, >= ", recv_rows, ", ", n, ", ", de,
             "] receiver-major, got ", edge.sizes());
  } else {
    JP_CHECK(
        edge.dim() == 3 && edge.size(0) >= recv_rows && edge.size(1) == n && edge.size(2) == de,
        "SftLayer: edge must be [>= ", recv_rows, ", ", n, ", ", de, "] receiver-major, got ",
        edge.sizes());
  }
  // One body for C copies; one scene is C = 1 (views, no copies).
  const auto x = copies ? node : node.unsqueeze(0);  // [C, N, D]
  const auto e = copies ? edge : edge.unsqueeze(0);  // [C or 1, >= R, N, D_e]
  auto node_rows = leading(x, 1, recv_rows);         // [C, R, D]

  // memory[j, i] = relu(LN(W_e E[j, i] + (W_s x_j + b) + W_t x_i)): the [N, N, 3D] concat of the
  // reference is never built (architecture.md §4).
  auto recv = at::linear(node_rows, memory_weight(1), memory_linear_->bias);  // [C, R, D]
  auto send = at::matmul(x, memory_weight(2).t());                            // [C, N, D]
  auto pre = at::matmul(leading(e, 1, recv_rows), memory_weight(0).t()) + recv.unsqueeze(2) +
             send.unsqueeze(1);  // [C, R, N, D]
  auto memory = memory_norm_(pre).relu();

  SftLayerOutput out;
  if (options_.update_edge()) {
    out.edge =
        norm_edge_(leading(e, 1, edge_rows) + proj_edge_->forward(leading(memory, 1, edge_rows)));
  } else {
    out.edge = e;
  }

  // Folded attention: score_ijh = (W_k,h^T q_jh) . m_ij (+ q_jh . b_k,h, constant over i).
  auto qk = folded_query(node_rows);                                 // [C, R, H, D]
  auto attn = at::matmul(qk, memory.transpose(-1, -2)).softmax(-1);  // [C, R, H, N]
  torch::Tensor weight_sum;
  const double p = multihead_attn_->options().dropout();
  if (is_training() && p > 0.0) {
    attn = torch::dropout(attn, p, /*train=*/true);  // same per-weight dropout as the reference
    weight_sum = attn.sum(-1);                       // [C, R, H]
  }
  auto agg = at::matmul(attn, memory);  // [C, R, H, D]
  out.node = finish(node_rows, attention_output(agg, weight_sum));
  if (!copies) {
    out.node = out.node.squeeze(0);
    out.edge = out.edge.squeeze(0);
  }
  return out;
}

bool SftLayerImpl::fused_train_applicable(const torch::Tensor& node,
                                          const torch::Tensor& edge) const {
  return node.dim() == 2 && node.size(1) == options_.d_model() && node.device().is_cpu() &&
         node.scalar_type() == torch::kFloat && edge.dim() == 3 &&
         sft_pair_train_applies(edge, pair_weights(), options_.n_head());
}

SftPairWeights SftLayerImpl::pair_weights() const {
  SftPairWeights pw;
  pw.w_mem = memory_weight(0);
  pw.mem_gamma = memory_norm_->weight;
  pw.mem_beta = memory_norm_->bias;
  if (options_.update_edge()) {
    pw.w_edge = edge_linear_->weight;
    pw.edge_bias = edge_linear_->bias;
    pw.g_gamma = edge_norm_->weight;
    pw.g_beta = edge_norm_->bias;
    pw.e_gamma = norm_edge_->weight;
    pw.e_beta = norm_edge_->bias;
  }
  pw.eps = kNormEps;
  return pw;
}

SftLayerOutput SftLayerImpl::forward_fused_train(const torch::Tensor& node,
                                                 const torch::Tensor& edge, SftRows rows) {
  const int64_t n = node.size(0);
  const int64_t de = options_.d_edge();
  if (!fused_train_applicable(node, edge)) return forward_factorized(node, edge, rows);
  const int64_t recv_rows = rows.receivers < 0 ? n : rows.receivers;
  const int64_t edge_rows =
      options_.update_edge() ? (rows.edge_receivers < 0 ? recv_rows : rows.edge_receivers) : 0;
  JP_CHECK(recv_rows >= 1 && recv_rows <= n && edge_rows <= recv_rows,
           "SftLayer: bad receiver rows ", recv_rows, "/", edge_rows, " for N = ", n);
  JP_CHECK(edge.size(0) >= recv_rows && edge.size(1) == n && edge.size(2) == de,
           "SftLayer: edge must be [>= ", recv_rows, ", ", n, ", ", de, "] receiver-major");
  auto node_rows = leading(node, 0, recv_rows);
  // The receiver and sender projections on the packed kernels as well (linear_train).
  auto recv = packed_linear(node_rows, memory_weight(1), memory_linear_->bias, nullptr);  // [R, D]
  auto send = packed_linear(node, memory_weight(2), {}, nullptr);                         // [N, D]
  auto qk = folded_query(node_rows);  // [R, H, D]
  torch::Tensor mask;
  const double p = multihead_attn_->options().dropout();
  if (is_training() && p > 0.0) {
    // The reference's per-weight dropout of the attention, as a scaled keep mask.
    mask = torch::empty({recv_rows, options_.n_head(), n}, node.options())
               .bernoulli_(1.0 - p)
               .div_(1.0 - p);
  }
  auto pair =
      sft_pair_train(leading(edge, 0, recv_rows), recv, send, qk, mask, pair_weights(), edge_rows);
  SftLayerOutput out;
  out.edge = options_.update_edge() ? pair.edge : edge;
  out.node = finish(node_rows, attention_output(pair.agg, pair.weight_sum));
  return out;
}

bool SftLayerImpl::fused_applicable(const torch::Tensor& node, const torch::Tensor& edge) const {
  const bool need_grad =
      torch::GradMode::is_enabled() &&
      (node.requires_grad() || edge.requires_grad() || memory_linear_->weight.requires_grad());
  return !need_grad && !is_training() && node.device().is_cpu() && edge.device().is_cpu() &&
         node.scalar_type() == torch::kFloat && edge.scalar_type() == torch::kFloat &&
         options_.d_model() % 16 == 0 && options_.d_edge() % 16 == 0 &&
         packs_.find(memory_weight(0)) != nullptr &&
         (!options_.update_edge() || edge_linear_->packed() != nullptr);
}

void SftLayerImpl::train(bool on) {
  if (on) packs_.clear();
  torch::nn::Module::train(on);
}

void SftLayerImpl::pack_weights(kernels::KernelIsa isa) {
  packs_.pack(query_weight(), isa);
  for (int64_t block = 0; block < 3; ++block) packs_.pack(memory_weight(block), isa);
}

torch::Tensor SftLayerImpl::forward_fused_inplace(const torch::Tensor& node, torch::Tensor& edge,
                                                  SftRows rows, int64_t tile_rows,
                                                  const EdgeEmbedding* embed,
                                                  const CopyShared* shared) {
  JP_CHECK(fused_applicable(node, edge),
           "SftLayer::forward_fused_inplace: needs prepared weights (prepare_inference), eval "
           "mode, no grad, CPU float32");
  torch::NoGradGuard no_grad;
  const int64_t n = node.size(0);
  const int64_t dm = options_.d_model();
  const int64_t de = options_.d_edge();
  const int64_t heads = options_.n_head();
  const int64_t recv_rows = rows.receivers < 0 ? n : rows.receivers;
  const int64_t edge_rows =
      options_.update_edge() ? (rows.edge_receivers < 0 ? recv_rows : rows.edge_receivers) : 0;
  JP_CHECK(recv_rows >= 1 && recv_rows <= n && edge_rows <= recv_rows,
           "SftLayer: bad receiver rows");
  JP_CHECK(edge.is_contiguous() && edge.dim() == 3 && edge.size(0) == n && edge.size(1) == n &&
               edge.size(2) == de,
           "SftLayer: fused path needs a contiguous [N, N, D_e] edge");
  const auto node_c = node.contiguous();
  if (embed != nullptr) {
    JP_CHECK(embed->rpe.is_contiguous() && embed->rpe.size(0) == n && embed->rpe.size(1) == n &&
                 embed->weight.size(0) == de,
             "SftLayer: bad edge embedding inputs");
  }
  const torch::Tensor* edge_projection = shared != nullptr ? &shared->edge_projection : nullptr;
  if (edge_projection != nullptr) {
    JP_CHECK(embed == nullptr && edge_projection->defined() && edge_projection->is_contiguous() &&
                 edge_projection->scalar_type() == torch::kFloat && edge_projection->dim() == 3 &&
                 edge_projection->size(0) == n && edge_projection->size(1) == n &&
                 edge_projection->size(2) == dm,
             "SftLayer: the edge projection must be a contiguous float [N, N, D] (project_edge)");
  }
  const int64_t channels = embed != nullptr ? embed->rpe.size(2) : 0;
  const torch::Tensor embed_wt =
      embed != nullptr ? embed->weight.t().contiguous() : torch::Tensor();  // [C, D_e]

  // Per-token terms, O(N D^2).
  const auto w_e = memory_weight(0), w_s = memory_weight(1), w_t = memory_weight(2);
  const kernels::PackedB* w_mem = packs_.find(w_e);
  const auto recv = packed_linear(node_c.narrow(0, 0, recv_rows), w_s, memory_linear_->bias,
                                  packs_.find(w_s))
                        .contiguous();                                              // [R, D]
  const auto send = packed_linear(node_c, w_t, {}, packs_.find(w_t)).contiguous();  // [N, D]
  const auto qk = folded_query(node_c.narrow(0, 0, recv_rows)).contiguous();        // [R, H, D]
  const kernels::PackedB* w_edge =
      options_.update_edge() ? edge_linear_->packed() : nullptr;  // W_pe [D_e, D]

  int64_t tile = tile_rows > 0 ? tile_rows : std::max<int64_t>(1, kTileBytes / (n * dm * 4));
  tile = std::min(tile, recv_rows);
  auto opts = node.options();
  const bool bmm_attention = heads != kernels::kAttentionHeads;
  auto agg = torch::empty({recv_rows, heads, dm}, opts);

  // Receivers below `own` attend over all senders; those from `own` on (with a shared attention)
  // over the senders below shared->from only, merged with the shared part.
  int64_t own = recv_rows;
  if (shared != nullptr && shared->agg.defined()) {
    const int64_t from = shared->from;
    JP_CHECK(from >= 1 && from < n && edge_rows <= from && !bmm_attention &&
                 shared->agg.size(0) == n - from && shared->lse.size(0) == n - from,
             "SftLayer: the shared attention does not fit these inputs (share_across_copies)");
    JP_CHECK(torch::equal(node_c.narrow(0, from, n - from), shared->rows), "SftLayer: node rows ",
             from, " .. ", n - 1, " differ from those the shared attention was computed from");
    own = std::min(from, recv_rows);
  }

  kernels::MemoryEdgeTile kt;
  kt.send = fptr(send);
  kt.mem_gamma = fptr(memory_norm_->weight);
  kt.mem_beta = fptr(memory_norm_->bias);
  kt.w_mem = w_mem;
  kt.senders = n;
  if (options_.update_edge()) {
    kt.w_edge = w_edge;
    kt.edge_bias = fptr(edge_linear_->bias);
    kt.g_gamma = fptr(edge_norm_->weight);
    kt.g_beta = fptr(edge_norm_->bias);
    kt.e_gamma = fptr(norm_edge_->weight);
    kt.e_beta = fptr(norm_edge_->bias);
  }
  kt.eps = static_cast<float>(kNormEps);

  // Tiles are independent (each writes its own edge rows and attention rows), so the threads
  // take whole tiles, one at a time from a shared queue (parallel_dynamic), each thread with its
  // own tile buffers. The outputs do not depend on which thread computes a tile.
  const int64_t n_tiles = (own + tile - 1) / tile;
  // The shared receivers' tiles hold their pairs with this copy's senders below `from` only.
  const int64_t from = own < recv_rows ? shared->from : 0;
  const int64_t shared_tile =
      from > 0 ? std::clamp<int64_t>(kTileBytes / (from * dm * 4), 1, tile * n / from) : 1;
  const int64_t n_shared_tiles = (recv_rows - own + shared_tile - 1) / shared_tile;
  parallel_dynamic(n_tiles + n_shared_tiles, [&](WorkQueue& tiles) {
    auto mem_buf = torch::empty({tile * n, dm}, opts);
    auto score_buf = bmm_attention ? torch::empty({tile, heads, n}, opts) : torch::Tensor();
    auto prob_buf = bmm_attention ? torch::empty({tile, heads, n}, opts) : torch::Tensor();
    // Shared receivers: their projection rows over the senders below `from` (contiguous) and
    // the log-sum-exp of each row's scores.
    auto gathered = from > 0 ? torch::empty({shared_tile * from, dm}, opts) : torch::Tensor();
    std::vector<float> lse(static_cast<size_t>(from > 0 ? shared_tile * heads : 0));
    kernels::MemoryEdgeTile t = kt;
    for (int64_t ti; tiles.take(ti);) {
      if (ti >= n_tiles) {
        // A tile of receivers with a shared part: the memory and attention over this copy's
        // senders below `from`, then the merge with the shared senders' attention.
        const int64_t j0 = own + (ti - n_tiles) * shared_tile;
        const int64_t rt = std::min(shared_tile, recv_rows - j0);
        float* g = gathered.data_ptr<float>();
        const float* p = fptr(*edge_projection);
        for (int64_t r = 0; r < rt; ++r) {
          std::copy(p + (j0 + r) * n * dm, p + (j0 + r) * n * dm + from * dm, g + r * from * dm);
        }
        kernels::MemoryEdgeTile u = kt;
        u.rows = rt;
        u.senders = from;
        u.edge_pairs = 0;
        u.edge = edge.data_ptr<float>() + j0 * n * de;  // not read: the projection is given
        u.mem = mem_buf.data_ptr<float>();
        u.recv = fptr(recv) + j0 * dm;
        u.edge_projection = g;
        kernels::memory_edge_rows(u);
        float* agg_rows = agg.data_ptr<float>() + j0 * heads * dm;
        kernels::attention_rows(u.mem, fptr(qk) + j0 * heads * dm, agg_rows, rt, from, dm,
                                lse.data());
        kernels::merge_attention_rows(agg_rows, lse.data(),
                                      fptr(shared->agg) + (j0 - from) * heads * dm,
                                      fptr(shared->lse) + (j0 - from) * heads, rt, dm);
        continue;
      }
      const int64_t j0 = ti * tile;
      const int64_t rt = std::min(tile, own - j0);
      float* e_tile = edge.data_ptr<float>() + j0 * n * de;
      if (embed != nullptr) {
        kernels::rpe_embed_rows(fptr(embed->rpe) + j0 * n * channels, fptr(embed_wt),
                                fptr(embed->bias), fptr(embed->gamma), fptr(embed->beta), e_tile,
                                rt * n, channels, de, kt.eps);
      }
      auto mem = mem_buf.narrow(0, 0, rt * n);
      // The memory rows of the tile and, for its first edge_rows - j0 receivers, the edge
      // update (in place on the edge rows; the attention below reads only the memory).
      t.edge = e_tile;
      t.mem = mem.data_ptr<float>();
      t.recv = fptr(recv) + j0 * dm;
      t.rows = rt;
      t.edge_pairs = std::clamp<int64_t>(edge_rows - j0, 0, rt) * n;
      t.edge_projection =
          edge_projection != nullptr ? fptr(*edge_projection) + j0 * n * dm : nullptr;
      kernels::memory_edge_rows(t);
      auto agg_rows = agg.narrow(0, j0, rt);
      if (!bmm_attention) {
        kernels::attention_rows(mem.data_ptr<float>(), fptr(qk) + j0 * heads * dm,
                                agg_rows.data_ptr<float>(), rt, n, dm);
      } else {
        auto mem3 = mem.view({rt, n, dm});
        auto scores = score_buf.narrow(0, 0, rt);
        auto probs = prob_buf.narrow(0, 0, rt);
        at::bmm_out(scores, qk.narrow(0, j0, rt), mem3.transpose(1, 2));
        at::_softmax_out(probs, scores, /*dim=*/-1, /*half_to_float=*/false);
        at::bmm_out(agg_rows, probs, mem3);
      }
    }
  });
  return finish(node_c.narrow(0, 0, recv_rows), attention_output(agg, torch::Tensor()));
}

CopyShared SftLayerImpl::share_across_copies(const torch::Tensor& node, const torch::Tensor& edge,
                                             SftRows rows, int64_t from) {
  JP_CHECK(fused_applicable(node, edge) && node.dim() == 2 && edge.dim() == 3 &&
               edge.is_contiguous() && edge.size(0) == node.size(0) &&
               edge.size(1) == node.size(0) && edge.size(2) == options_.d_edge(),
           "SftLayer::share_across_copies: needs prepared weights, node [N, D] and a contiguous "
           "edge [N, N, D_e] on the CPU in float");
  const int64_t n = node.size(0);
  JP_CHECK(from >= 0 && from <= n, "SftLayer::share_across_copies: bad row ", from, " of ", n);
  torch::NoGradGuard no_grad;
  CopyShared s;
  s.edge_projection = project_edge(edge);
  s.from = from;
  const int64_t dm = options_.d_model();
  const int64_t heads = options_.n_head();
  const int64_t recv_rows = rows.receivers < 0 ? n : rows.receivers;
  const int64_t edge_rows =
      options_.update_edge() ? (rows.edge_receivers < 0 ? recv_rows : rows.edge_receivers) : 0;
  // Nothing else to share: no receiver at or above `from`, edges of shared receivers updated in
  // the layer, or no sender below `from` (the copies would be the same).
  if (from < 1 || from >= recv_rows || edge_rows > from || heads != kernels::kAttentionHeads) {
    return s;
  }
  const int64_t m = n - from;
  s.rows = node.narrow(0, from, m).clone(at::MemoryFormat::Contiguous);
  const auto w_s = memory_weight(1), w_t = memory_weight(2);
  const auto recv =
      packed_linear(s.rows, w_s, memory_linear_->bias, packs_.find(w_s)).contiguous();  // [M, D]
  const auto send = packed_linear(s.rows, w_t, {}, packs_.find(w_t)).contiguous();      // [M, D]
  const auto qk = folded_query(s.rows).contiguous();                                    // [M, H, D]
  s.agg = torch::empty({m, heads, dm}, node.options());
  s.lse = torch::empty({m, heads}, node.options());
  const int64_t de = options_.d_edge();
  kernels::MemoryEdgeTile kt;
  kt.send = fptr(send);
  kt.mem_gamma = fptr(memory_norm_->weight);
  kt.mem_beta = fptr(memory_norm_->bias);
  kt.w_mem = packs_.find(memory_weight(0));
  kt.rows = 1;
  kt.senders = m;
  kt.edge_pairs = 0;
  kt.eps = static_cast<float>(kNormEps);
  // One receiver row at a time (its shared senders are contiguous in the projection), rows
  // shared out in blocks.
  constexpr int64_t kBlock = 8;
  parallel_dynamic((m + kBlock - 1) / kBlock, [&](WorkQueue& blocks) {
    auto mem = torch::empty({m, dm}, node.options());
    kernels::MemoryEdgeTile t = kt;
    t.mem = mem.data_ptr<float>();
    for (int64_t b; blocks.take(b);) {
      for (int64_t r = b * kBlock; r < std::min(m, (b + 1) * kBlock); ++r) {
        const int64_t pair0 = (from + r) * n + from;   // (receiver from + r, sender from)
        t.edge = edge.data_ptr<float>() + pair0 * de;  // not read: the projection is given
        t.recv = fptr(recv) + r * dm;
        t.edge_projection = fptr(s.edge_projection) + pair0 * dm;
        kernels::memory_edge_rows(t);
        kernels::attention_rows(t.mem, fptr(qk) + r * heads * dm,
                                s.agg.data_ptr<float>() + r * heads * dm, 1, m, dm,
                                s.lse.data_ptr<float>() + r * heads);
      }
    }
  });
  return s;
}

torch::Tensor SftLayerImpl::project_edge(const torch::Tensor& edge) {
  JP_CHECK(edge.dim() == 3 && edge.size(2) == options_.d_edge() && fused_applicable(edge, edge),
           "SftLayer::project_edge: needs prepared weights and a CPU float [N, N, D_e] edge");
  torch::NoGradGuard no_grad;
  const auto w_e = memory_weight(0);
  return packed_linear(edge.contiguous(), w_e, {}, packs_.find(w_e));  // [N, N, D]
}

}  // namespace jp::models
