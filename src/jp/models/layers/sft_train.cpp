#include "jp/models/layers/sft_train.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <torch/autograd.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <mutex>
#include <vector>

#include "jp/core/check.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/layers/sft_train_kernels.h"
#include "jp/models/parallel.h"
#include "jp/models/precision.h"

namespace jp::models {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::Variable;
using torch::autograd::variable_list;

// Pair rows per tile: 512 rows of D = 128 floats are 256 KiB, so that a tile's GEMM output and
// the rows its kernels stream over stay in a 1 MiB L2.
constexpr int64_t kTilePairs = 512;

float* fptr(const torch::Tensor& t) { return t.data_ptr<float>(); }
const float* cptr(const torch::Tensor& t) { return t.data_ptr<float>(); }

bool is_cpu_float(const torch::Tensor& t) {
  return t.defined() && t.device().is_cpu() && t.scalar_type() == torch::kFloat;
}

// Receiver rows per tile for N senders.
int64_t tile_rows(int64_t senders) { return std::max<int64_t>(1, kTilePairs / senders); }

// Runs body(tile_begin_row, tile_rows, block) over row tiles of `rows` receivers with N senders.
// The tiles form a fixed number of blocks of consecutive tiles (about 8 per thread), which
// torch's threads take dynamically (parallel_dynamic: the faster thread takes more, and the first
// rows, which also update their edges, even out). `block` numbers the block, so that per-block
// sums can be added in block order afterwards: the same grouping at one thread count whichever
// thread ran a block.
template <typename Body>
void for_tiles(int64_t rows, int64_t senders, Body body) {
  const int64_t tile = tile_rows(senders);
  const int64_t n_tiles = (rows + tile - 1) / tile;
  const int64_t threads = std::max(1, at::get_num_threads());
  const int64_t blocks = threads <= 1 ? 1 : std::min<int64_t>(n_tiles, 8 * threads);
  parallel_dynamic(blocks, [&](WorkQueue& queue) {
    for (int64_t b; queue.take(b);) {
      for (int64_t ti = b * n_tiles / blocks; ti < (b + 1) * n_tiles / blocks; ++ti) {
        const int64_t j0 = ti * tile;
        body(j0, std::min(tile, rows - j0), b);
      }
    }
  });
}

// W [N, K] with unit column stride (a column slice of a wider weight works) packed as B = W^T.
kernels::PackedB pack(const torch::Tensor& w) {
  JP_CHECK(w.dim() == 2 && w.stride(1) == 1, "sft_pair_train: weight needs unit column stride");
  return kernels::pack_linear_weight(cptr(w), w.size(0), w.size(1), w.stride(0));
}

// Per-chunk sums of the backward (the weight and norm-parameter gradients, d_send), added in chunk
// order afterwards.
struct ChunkSums {
  ChunkSums() = default;
  ChunkSums(int64_t dm, int64_t de, int64_t n, const torch::TensorOptions& opts)
      : w_mem(torch::zeros({dm, de}, opts)),
        mem_gamma(torch::zeros({dm}, opts)),
        mem_beta(torch::zeros({dm}, opts)),
        w_edge(torch::zeros({de, dm}, opts)),
        edge_bias(torch::zeros({de}, opts)),
        g_gamma(torch::zeros({de}, opts)),
        g_beta(torch::zeros({de}, opts)),
        e_gamma(torch::zeros({de}, opts)),
        e_beta(torch::zeros({de}, opts)),
        send(torch::zeros({n, dm}, opts)) {}
  ChunkSums& operator+=(const ChunkSums& o) {
    w_mem += o.w_mem;
    mem_gamma += o.mem_gamma;
    mem_beta += o.mem_beta;
    w_edge += o.w_edge;
    edge_bias += o.edge_bias;
    g_gamma += o.g_gamma;
    g_beta += o.g_beta;
    e_gamma += o.e_gamma;
    e_beta += o.e_beta;
    send += o.send;
    return *this;
  }
  torch::Tensor w_mem, mem_gamma, mem_beta, w_edge, edge_bias, g_gamma, g_beta, e_gamma, e_beta,
      send;
};

class SftPairFunction : public torch::autograd::Function<SftPairFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, Variable edge, Variable recv, Variable send,
                               Variable qk, Variable mask, Variable w_mem, Variable mem_gamma,
                               Variable mem_beta, Variable w_edge, Variable edge_bias,
                               Variable g_gamma, Variable g_beta, Variable e_gamma, Variable e_beta,
                               int64_t edge_rows, double eps) {
    const int64_t rows = edge.size(0);
    const int64_t n = edge.size(1);
    const int64_t de = edge.size(2);
    const int64_t dm = recv.size(1);
    const int64_t heads = qk.size(1);
    const float epsf = static_cast<float>(eps);
    const auto opts = edge.options();
    const bool has_mask = mask.numel() > 0;

    auto xhat_m = torch::empty({rows, n, dm}, opts);
    auto rstd_m = torch::empty({rows, n}, opts);
    auto xhat_g = torch::empty({edge_rows, n, de}, opts);
    auto rstd_g = torch::empty({edge_rows, n}, opts);
    auto edge_out = torch::empty({edge_rows, n, de}, opts);
    auto agg = torch::empty({rows, heads, dm}, opts);
    auto weight_sum = torch::empty({has_mask ? rows : 0, heads}, opts);
    // The kernels read the keep mask sender-major, one vector of heads per sender.
    const auto mask_t = has_mask ? mask.transpose(1, 2).contiguous() : torch::Tensor();

    const auto w_mem_packed = pack(w_mem);
    const auto w_edge_packed = edge_rows > 0 ? pack(w_edge) : kernels::PackedB{};
    const int64_t tile = tile_rows(n);
    for_tiles(rows, n, [&](int64_t j0, int64_t rt, int64_t /*chunk*/) {
      const int64_t pairs = rt * n;
      const int64_t p0 = j0 * n;
      thread_local std::vector<float> mem_buf;
      mem_buf.resize(static_cast<size_t>(tile * n * dm));
      float* m = mem_buf.data();
      kernels::gemm(cptr(edge) + p0 * de, pairs, w_mem_packed, m);
      kernels::sft_memory_forward(m, cptr(recv) + j0 * dm, cptr(send), cptr(mem_gamma),
                                  cptr(mem_beta), fptr(xhat_m) + p0 * dm, fptr(rstd_m) + p0, m, rt,
                                  n, dm, epsf);
      kernels::sft_attention_forward(m, cptr(qk) + j0 * heads * dm,
                                     has_mask ? cptr(mask_t) + p0 * heads : nullptr,
                                     fptr(agg) + j0 * heads * dm,
                                     has_mask ? fptr(weight_sum) + j0 * heads : nullptr, rt, n, dm);
      const int64_t edge_pairs = std::clamp<int64_t>(edge_rows - j0, 0, rt) * n;
      if (edge_pairs > 0) {
        float* g = fptr(edge_out) + p0 * de;
        kernels::gemm(m, edge_pairs, w_edge_packed, g, cptr(edge_bias));
        kernels::sft_edge_forward(g, cptr(edge) + p0 * de, cptr(g_gamma), cptr(g_beta),
                                  cptr(e_gamma), cptr(e_beta), fptr(xhat_g) + p0 * de,
                                  fptr(rstd_g) + p0, g, edge_pairs, de, epsf);
      }
    });

    ctx->save_for_backward({edge, qk, mask_t.defined() ? mask_t : mask, w_mem, mem_gamma, mem_beta,
                            w_edge, g_gamma, g_beta, e_gamma, e_beta});
    ctx->saved_data["xhat_m"] = xhat_m;
    ctx->saved_data["rstd_m"] = rstd_m;
    ctx->saved_data["xhat_g"] = xhat_g;
    ctx->saved_data["rstd_g"] = rstd_g;
    ctx->saved_data["edge_rows"] = edge_rows;
    ctx->saved_data["eps"] = eps;
    ctx->saved_data["has_mask"] = has_mask;
    if (!has_mask) ctx->mark_non_differentiable({weight_sum});
    return {agg, weight_sum, edge_out};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto& edge = saved[0];
    const auto& qk = saved[1];
    const auto& mask_t = saved[2];  // [R, N, H] sender-major (empty without dropout)
    const auto& w_mem = saved[3];
    const auto& mem_gamma = saved[4];
    const auto& mem_beta = saved[5];
    const auto& w_edge = saved[6];
    const auto& g_gamma = saved[7];
    const auto& g_beta = saved[8];
    const auto& e_gamma = saved[9];
    const auto& e_beta = saved[10];
    const auto xhat_m = ctx->saved_data["xhat_m"].toTensor();
    const auto rstd_m = ctx->saved_data["rstd_m"].toTensor();
    const auto xhat_g = ctx->saved_data["xhat_g"].toTensor();
    const auto rstd_g = ctx->saved_data["rstd_g"].toTensor();
    const int64_t edge_rows_saved = ctx->saved_data["edge_rows"].toInt();
    const float epsf = static_cast<float>(ctx->saved_data["eps"].toDouble());
    const bool has_mask = ctx->saved_data["has_mask"].toBool();

    const int64_t rows = edge.size(0);
    const int64_t n = edge.size(1);
    const int64_t de = edge.size(2);
    const int64_t dm = xhat_m.size(2);
    const auto opts = edge.options();
    auto d_agg = grads[0].defined() ? grads[0].contiguous() : torch::zeros_like(qk);
    const auto d_wsum = has_mask && grads[1].defined() ? grads[1].contiguous() : torch::Tensor();
    const int64_t heads = qk.size(1);
    const auto d_edge_out = grads[2].defined() ? grads[2].contiguous() : torch::Tensor();
    const int64_t edge_rows = d_edge_out.defined() ? edge_rows_saved : 0;

    auto d_edge = torch::empty({rows, n, de}, opts);
    auto d_qk = torch::empty({rows, heads, dm}, opts);
    auto d_recv = torch::zeros({rows, dm}, opts);
    // B operands of the two backward products by weights: d memory (edge update) = d_g W_pe and
    // d edge = d_pre W_e, each packed as the Linear weight W^T.
    const auto w_edge_t = edge_rows > 0 ? w_edge.t().contiguous() : torch::Tensor();
    const auto w_edge_t_packed = edge_rows > 0 ? pack(w_edge_t) : kernels::PackedB{};
    const auto w_mem_t = w_mem.t().contiguous();  // [D_e, D]
    const auto w_mem_t_packed = pack(w_mem_t);
    std::mutex sums_mutex;
    std::map<int64_t, ChunkSums> sums;
    const int64_t tile = tile_rows(n);
    for_tiles(rows, n, [&](int64_t j0, int64_t rt, int64_t chunk) {
      ChunkSums* s = nullptr;
      {
        std::lock_guard<std::mutex> lock(sums_mutex);
        auto it = sums.find(chunk);
        if (it == sums.end()) it = sums.emplace(chunk, ChunkSums(dm, de, n, opts)).first;
        s = &it->second;
      }
      const int64_t pairs = rt * n;
      const int64_t p0 = j0 * n;
      const int64_t edge_pairs = std::clamp<int64_t>(edge_rows - j0, 0, rt) * n;
      thread_local std::vector<float> buf;
      buf.resize(static_cast<size_t>(tile * n * (2 * dm + de) +
                                     (edge_pairs > 0 ? tile * n * (dm + de) : 0)));
      float* m = buf.data();                    // [P, D] memory
      float* d_mem = m + tile * n * dm;         // [P, D] its gradient, then d_pre in place
      float* d_dir = d_mem + tile * n * dm;     // [EP, D_e] the edge residual's gradient
      float* d_g = d_dir + tile * n * de;       // [EP, D_e]
      float* d_mem_edge = d_g + tile * n * de;  // [EP, D]
      // memory from its normalised rows, and the attention's gradient of it.
      kernels::sft_memory_recompute(cptr(xhat_m) + p0 * dm, cptr(mem_gamma), cptr(mem_beta), m,
                                    pairs, dm);
      kernels::sft_attention_backward(
          m, cptr(qk) + j0 * heads * dm, has_mask ? cptr(mask_t) + p0 * heads : nullptr,
          cptr(d_agg) + j0 * heads * dm, d_wsum.defined() ? cptr(d_wsum) + j0 * heads : nullptr,
          d_mem, fptr(d_qk) + j0 * heads * dm, rt, n, dm);
      const float* e_rows = cptr(edge) + p0 * de;
      if (edge_pairs > 0) {
        kernels::sft_edge_backward(cptr(d_edge_out) + p0 * de, e_rows, cptr(xhat_g) + p0 * de,
                                   cptr(rstd_g) + p0, cptr(g_gamma), cptr(g_beta), cptr(e_gamma),
                                   cptr(e_beta), d_dir, d_g, fptr(s->g_gamma), fptr(s->g_beta),
                                   fptr(s->e_gamma), fptr(s->e_beta), fptr(s->edge_bias),
                                   edge_pairs, de, epsf);
        kernels::gemm(d_g, edge_pairs, w_edge_t_packed, d_mem_edge);
        kernels::gemm_tn_acc(d_g, de, m, dm, fptr(s->w_edge), de, dm, edge_pairs);
      }
      kernels::sft_memory_backward(d_mem, edge_pairs > 0 ? d_mem_edge : nullptr, edge_pairs,
                                   cptr(xhat_m) + p0 * dm, cptr(rstd_m) + p0, cptr(mem_gamma),
                                   cptr(mem_beta), d_mem, fptr(s->mem_gamma), fptr(s->mem_beta),
                                   fptr(d_recv) + j0 * dm, fptr(s->send), rt, n, dm);
      kernels::gemm_tn_acc(d_mem, dm, e_rows, de, fptr(s->w_mem), dm, de, pairs);
      float* de_rows = fptr(d_edge) + p0 * de;
      kernels::gemm(d_mem, pairs, w_mem_t_packed, de_rows);
      for (int64_t k = 0; k < edge_pairs * de; ++k) de_rows[k] += d_dir[k];
    });

    ChunkSums total;
    for (auto& [chunk, s] : sums) {
      (void)chunk;
      if (!total.send.defined()) {
        total = s;
        continue;
      }
      total += s;
    }
    const bool edge_grads = edge_rows > 0;
    return {d_edge,
            d_recv,
            total.send,
            d_qk,
            Variable(),
            total.w_mem,
            total.mem_gamma,
            total.mem_beta,
            edge_grads ? total.w_edge : Variable(),
            edge_grads ? total.edge_bias : Variable(),
            edge_grads ? total.g_gamma : Variable(),
            edge_grads ? total.g_beta : Variable(),
            edge_grads ? total.e_gamma : Variable(),
            edge_grads ? total.e_beta : Variable(),
            Variable(),
            Variable()};
  }
};

class RpeEmbeddingFunction : public torch::autograd::Function<RpeEmbeddingFunction> {
 public:
  // rpe_rm: [N, N, C] receiver-major, contiguous.
  static variable_list forward(AutogradContext* ctx, Variable rpe_rm, Variable weight,
                               Variable bias, Variable gamma, Variable beta, double eps) {
    const int64_t n = rpe_rm.size(0);
    const int64_t channels = rpe_rm.size(2);
    const int64_t de = weight.size(0);
    const int64_t rows = n * n;
    const auto opts = rpe_rm.options();
    auto xhat = torch::empty({n, n, de}, opts);
    auto rstd = torch::empty({n, n}, opts);
    auto e = torch::empty({n, n, de}, opts);
    const auto weight_t = weight.t().contiguous();  // [C, D_e]
    const float epsf = static_cast<float>(eps);
    jp::models::parallel_for(0, rows, kTilePairs, [&](int64_t begin, int64_t end) {
      kernels::sft_rpe_embed_forward(cptr(rpe_rm) + begin * channels, cptr(weight_t), cptr(bias),
                                     cptr(gamma), cptr(beta), fptr(xhat) + begin * de,
                                     fptr(rstd) + begin, fptr(e) + begin * de, end - begin,
                                     channels, de, epsf);
    });
    ctx->save_for_backward({rpe_rm, gamma, beta});
    ctx->saved_data["xhat"] = xhat;
    ctx->saved_data["rstd"] = rstd;
    return {e};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto& rpe_rm = saved[0];
    const auto& gamma = saved[1];
    const auto& beta = saved[2];
    const auto xhat = ctx->saved_data["xhat"].toTensor();
    const auto rstd = ctx->saved_data["rstd"].toTensor();
    const int64_t n = rpe_rm.size(0);
    const int64_t channels = rpe_rm.size(2);
    const int64_t de = xhat.size(2);
    const int64_t rows = n * n;
    const auto opts = rpe_rm.options();
    const auto d_e = grads[0].contiguous();
    // Per chunk of rows: the Linear output's gradient in a chunk buffer, the norm and bias sums,
    // and W's gradient as (rpe^T d_x)^T; chunks added in order.
    struct Sums {
      torch::Tensor gamma, beta, bias, weight_t;
    };
    std::mutex mutex;
    std::map<int64_t, Sums> sums;
    jp::models::parallel_for(0, rows, kTilePairs, [&](int64_t begin, int64_t end) {
      Sums s{torch::zeros({de}, opts), torch::zeros({de}, opts), torch::zeros({de}, opts),
             torch::zeros({channels, de}, opts)};
      thread_local std::vector<float> d_x;
      for (int64_t r0 = begin; r0 < end; r0 += kTilePairs) {
        const int64_t count = std::min(kTilePairs, end - r0);
        d_x.resize(static_cast<size_t>(count * de));
        kernels::sft_rpe_embed_backward(cptr(d_e) + r0 * de, cptr(xhat) + r0 * de, cptr(rstd) + r0,
                                        cptr(gamma), cptr(beta), d_x.data(), fptr(s.gamma),
                                        fptr(s.beta), fptr(s.bias), count, de);
        kernels::gemm_tn_acc(cptr(rpe_rm) + r0 * channels, channels, d_x.data(), de,
                             fptr(s.weight_t), channels, de, count);
      }
      std::lock_guard<std::mutex> lock(mutex);
      sums.emplace(begin, std::move(s));
    });
    Sums total;
    for (auto& [begin, s] : sums) {
      (void)begin;
      if (!total.gamma.defined()) {
        total = s;
        continue;
      }
      total.gamma += s.gamma;
      total.beta += s.beta;
      total.bias += s.bias;
      total.weight_t += s.weight_t;
    }
    return {Variable(), total.weight_t.t().contiguous(), total.bias, total.gamma, total.beta,
            Variable()};
  }
};

}  // namespace

bool rpe_embedding_train_applies(const torch::Tensor& rpe, const RpeEmbeddingWeights& w) {
  return is_cpu_float(rpe) && !rpe.requires_grad() && !autocast_active(rpe.device()) &&
         rpe.dim() == 3 && is_cpu_float(w.weight) && is_cpu_float(w.bias) &&
         is_cpu_float(w.gamma) && is_cpu_float(w.beta) && w.weight.dim() == 2 &&
         w.weight.size(1) == rpe.size(0) && w.weight.size(0) % 16 == 0 && w.weight.size(0) <= 1024;
}

torch::Tensor rpe_embedding_train(const torch::Tensor& rpe, const RpeEmbeddingWeights& w) {
  JP_CHECK(rpe_embedding_train_applies(rpe, w) && rpe.size(1) == rpe.size(2),
           "rpe_embedding_train: inputs it does not take (rpe ", rpe.sizes(), ")");
  // E[j, i] from rpe[:, i, j]: receiver-major rows of C channels.
  const auto rpe_rm = rpe.permute({2, 1, 0}).contiguous();
  return RpeEmbeddingFunction::apply(rpe_rm, w.weight, w.bias, w.gamma, w.beta, w.eps)[0];
}

bool sft_pair_train_applies(const torch::Tensor& edge, const SftPairWeights& w, int64_t heads) {
  if (heads != kernels::kAttentionHeads) return false;
  auto ok_dim = [](int64_t d) { return d > 0 && d % 16 == 0 && d <= 1024; };
  if (!is_cpu_float(edge) || autocast_active(edge.device()) || !is_cpu_float(w.w_mem) ||
      !is_cpu_float(w.mem_gamma) || !is_cpu_float(w.mem_beta)) {
    return false;
  }
  if (w.w_edge.defined() &&
      (!is_cpu_float(w.w_edge) || !is_cpu_float(w.edge_bias) || !is_cpu_float(w.g_gamma) ||
       !is_cpu_float(w.g_beta) || !is_cpu_float(w.e_gamma) || !is_cpu_float(w.e_beta))) {
    return false;
  }
  return edge.dim() == 3 && w.w_mem.dim() == 2 && ok_dim(edge.size(2)) && ok_dim(w.w_mem.size(0)) &&
         w.w_mem.stride(1) == 1;
}

SftPairOutput sft_pair_train(const torch::Tensor& edge, const torch::Tensor& recv,
                             const torch::Tensor& send, const torch::Tensor& qk,
                             const torch::Tensor& mask, const SftPairWeights& w,
                             int64_t edge_rows) {
  JP_CHECK(qk.dim() == 3 && sft_pair_train_applies(edge, w, qk.size(1)) && is_cpu_float(qk) &&
               is_cpu_float(recv) && is_cpu_float(send),
           "sft_pair_train: inputs it does not take");
  const int64_t rows = edge.size(0);
  const int64_t n = edge.size(1);
  const int64_t dm = qk.size(2);
  JP_CHECK(recv.dim() == 2 && recv.size(0) == rows && recv.size(1) == dm && send.dim() == 2 &&
               send.size(0) == n && send.size(1) == dm && qk.size(0) == rows &&
               w.w_mem.size(0) == dm && w.w_mem.size(1) == edge.size(2),
           "sft_pair_train: shapes do not match (edge ", edge.sizes(), ", recv ", recv.sizes(),
           ", send ", send.sizes(), ", qk ", qk.sizes(), ")");
  JP_CHECK(edge_rows >= 0 && edge_rows <= rows && (edge_rows == 0 || w.w_edge.defined()),
           "sft_pair_train: bad edge rows ", edge_rows);
  JP_CHECK(!mask.defined() || mask.sizes() == at::IntArrayRef({rows, qk.size(1), n}),
           "sft_pair_train: mask must be [R, H, N]");
  // LibTorch 1.13's custom functions take no undefined tensor inputs: absent ones are empty.
  const auto none = torch::empty({0}, edge.options());
  auto given = [&](const torch::Tensor& t) { return t.defined() ? t : none; };
  auto outs = SftPairFunction::apply(edge.contiguous(), recv.contiguous(), send.contiguous(),
                                     qk.contiguous(), mask.defined() ? mask.contiguous() : none,
                                     w.w_mem, w.mem_gamma, w.mem_beta, given(w.w_edge),
                                     given(w.edge_bias), given(w.g_gamma), given(w.g_beta),
                                     given(w.e_gamma), given(w.e_beta), edge_rows, w.eps);
  SftPairOutput out;
  out.agg = outs[0];
  if (mask.defined()) out.weight_sum = outs[1];
  if (edge_rows > 0) out.edge = outs[2];
  return out;
}

}  // namespace jp::models
