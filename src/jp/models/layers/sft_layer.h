// SftLayer: one layer of SIMPL's Symmetric Fusion Transformer (simpl-spec.md §2.5).
//
// Edge layout (all paths, in and out): receiver-major, edge[j][i] = the reference's E[i, j], the
// description of sender i in receiver j's frame. With this layout the attention of receiver j
// reduces over a contiguous [N, D] block.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/dropout.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

#include "jp/models/layers/multihead_attention.h"
#include "jp/models/layers/packed_linear.h"
#include "jp/models/layers/sft_train.h"
#include "jp/models/simpl_options.h"

namespace jp::models {

struct SftLayerOptions {
  SftLayerOptions(int64_t d_model, int64_t d_edge) : d_model_(d_model), d_edge_(d_edge) {}
  TORCH_ARG(int64_t, d_model);
  TORCH_ARG(int64_t, d_edge);
  TORCH_ARG(int64_t, d_ffn) = 256;  // SymmetricFusionTransformer passes 2 * d_model (§2.6)
  TORCH_ARG(int64_t, n_head) = 8;
  TORCH_ARG(double, dropout) = 0.1;
  TORCH_ARG(bool, update_edge) = true;
};

// Which receivers a call must produce (exact savings when later stages need fewer, e.g. the last
// layer only feeds the actors to the decoder). -1 means all N.
struct SftRows {
  int64_t receivers = -1;       // node outputs for receivers j < receivers
  int64_t edge_receivers = -1;  // updated edges for rows j < edge_receivers (<= receivers)
};

struct SftLayerOutput {
  torch::Tensor node;  // [R, D] f32, receivers 0..R-1
  torch::Tensor edge;  // [R_e, N, D_e] f32 receiver-major (the input edge if !update_edge)
};

// Inputs of the fused RPE embedding (proj_rpe_scene = Linear -> LN -> ReLU), so that the first
// layer can build its edge tile in cache instead of reading a precomputed N x N x D tensor.
struct EdgeEmbedding {
  torch::Tensor rpe;     // [N(j), N(i), C] f32 contiguous receiver-major (rpe.permute(2, 1, 0))
  torch::Tensor weight;  // [D_e, C] Linear weight
  torch::Tensor bias;    // [D_e]
  torch::Tensor gamma;   // [D_e] LayerNorm weight
  torch::Tensor beta;    // [D_e] LayerNorm bias
};

// What several copies of one scene (the CVAE decoder's K latent samples) share in one layer,
// computed once by SftLayerImpl::share_across_copies and read by forward_fused_inplace:
// - the memory GEMM E W_e^T of every pair (the copies see the same edge);
// - when the copies differ only in their first `from` node rows (the actors, whose tokens carry
//   each copy's latent; the lanes are the same in every copy), the attention of the receivers
//   j >= from over the senders i >= from: the memory of those pairs depends on x_j, x_i and
//   e_ij only, so it is the same in every copy. Each copy computes its receivers j >= from over
//   its own senders i < from and merges the two softmax parts (merge_attention_rows). In a scene
//   of 12 actors and 189 lane tokens this is 88 % of the layer's pairs, computed once instead of
//   K times. Only where those receivers' edges are not updated in the layer (the CVAE's first
//   decoder layer updates the actors' edges only), and with the fused attention's 8 heads.
struct CopyShared {
  torch::Tensor edge_projection;  // E W_e^T, [N, N, D]
  int64_t from = 0;               // the shared receivers and senders: rows from .. N - 1
  torch::Tensor rows;             // the node rows from .. N - 1 the attention below was made from
  torch::Tensor agg;              // [N - from, H, D]; undefined: no attention is shared
  torch::Tensor lse;              // [N - from, H] (kernels::attention_rows)
};

class SftLayerImpl : public torch::nn::Module, public InferencePacked {
 public:
  explicit SftLayerImpl(const SftLayerOptions& options);

  // node: [N, D]; edge: [N, N, D_e] receiver-major. kFused runs forward_fused_train (it never
  // modifies `edge` here; FusionNet calls forward_fused_inplace directly for inference).
  SftLayerOutput forward(const torch::Tensor& node, const torch::Tensor& edge,
                         FusionPath path = FusionPath::kFactorized, SftRows rows = {});

  // The literal reference: concat memory, nn.MultiheadAttention maths. All receivers.
  SftLayerOutput forward_reference(const torch::Tensor& node, const torch::Tensor& edge);
  // Split memory projection + folded K/V attention (architecture.md §4); autograd-safe. One
  // scene: node [N, D], edge [N, N, D_e] -> node [R, D], edge [R_e, N, D_e]. Or C copies of a
  // scene at once (the CVAE decoder's K latent samples): node [C, N, D], edge [C or 1, N, N, D_e]
  // (1: shared by the copies) -> node [C, R, D], edge [C, R_e, N, D_e]. One body: a single scene
  // runs as C = 1.
  SftLayerOutput forward_factorized(const torch::Tensor& node, const torch::Tensor& edge,
                                    SftRows rows = {});
  // The same maths with the N x N pair chain as one autograd function (layers/sft_train.h):
  // fused tiles forward, a fused backward that keeps two [N, N, D] tensors instead of ATen's
  // eight. The training path of FusionPath::kFused; kFactorized where it does not apply (CUDA,
  // autocast, D % 16 != 0).
  SftLayerOutput forward_fused_train(const torch::Tensor& node, const torch::Tensor& edge,
                                     SftRows rows = {});
  // True when forward_fused_train takes these inputs (it runs forward_factorized otherwise).
  bool fused_train_applicable(const torch::Tensor& node, const torch::Tensor& edge) const;
  // Inference only (prepared: prepare_inference() in layers/packed_linear.h; no grad, eval, CPU
  // f32, contiguous inputs, D % 16 == 0): processes receiver
  // rows in tiles of `tile_rows` through GEMM -> memory LN/ReLU -> attention -> edge GEMM ->
  // edge LN, overwriting `edge` rows j < rows.edge_receivers with the updated edge. With `embed`,
  // the rows of `edge` are first computed from the RPE (edge is then only an output buffer).
  // Returns the node outputs [R, D].
  // With `shared` (share_across_copies() of the current edge and `rows`, not with `embed`) the
  // memory GEMM E W_e^T is read instead of computed, and the attention of the receivers >= from
  // over the senders >= from is taken from it: several calls on the same edge (the CVAE
  // decoder's K copies, whose first layer sees the same edge) compute those once. The node rows
  // >= from must be those `shared` was made from (checked).
  torch::Tensor forward_fused_inplace(const torch::Tensor& node, torch::Tensor& edge, SftRows rows,
                                      int64_t tile_rows, const EdgeEmbedding* embed = nullptr,
                                      const CopyShared* shared = nullptr);
  // What copies of a scene with this contiguous edge [N, N, D_e] share in this layer (CopyShared)
  // when their node rows >= from are `node`'s (from = N: only the memory GEMM). fused_applicable
  // inputs only.
  CopyShared share_across_copies(const torch::Tensor& node, const torch::Tensor& edge, SftRows rows,
                                 int64_t from);
  // E W_e^T for edge [N, N, D_e] receiver-major: [N, N, D] (fused_applicable inputs only).
  torch::Tensor project_edge(const torch::Tensor& edge);
  // True when forward_fused_inplace may be used for these inputs in the current mode, with the
  // weights it needs packed and unchanged since.
  bool fused_applicable(const torch::Tensor& node, const torch::Tensor& edge) const;

  // The pair memory relu(LN(W [E ; x_j ; x_i] + b)) by the reference formula, receiver-major
  // [N(j), N(i), D]; for tests against the reference's intermediates.
  torch::Tensor memory_reference(const torch::Tensor& node, const torch::Tensor& edge);

  const SftLayerOptions& options() const { return options_; }

  void train(bool on = true) override;
  // The blocks of the attention and memory weights the fused path multiplies by (the Linear
  // children pack their own weights).
  void pack_weights(kernels::KernelIsa isa) override;
  void drop_packs() override { packs_.clear(); }
  int64_t pack_count() const override { return packs_.size(); }

 private:
  // W_q: rows 0..D-1 of the attention's in_proj_weight.
  torch::Tensor query_weight() const;
  // Column block of proj_memory.0's weight [D, D_e + 2D]: 0 = W_e (edge), 1 = W_s (receiver
  // x_j), 2 = W_t (sender x_i).
  torch::Tensor memory_weight(int64_t block) const;
  // FFN block and norms, shared by all paths: x = norm2(node + drop2(attn)); norm3(x + ffn(x)).
  torch::Tensor finish(const torch::Tensor& node_rows, const torch::Tensor& attn_out);
  // Head-folded query: qk[j, h, :] = W_k,h^T q_jh / sqrt(hd) (the q . b_k term is constant over
  // senders and cancels in the softmax). [..., R, D] -> [..., R, H, D].
  torch::Tensor folded_query(const torch::Tensor& node_rows);
  // The weights of the pair chain, as sft_pair_train() takes them.
  SftPairWeights pair_weights() const;
  // o_jh = W_v,h agg_jh + b_v,h * weight_sum_jh, then out_proj; agg [..., R, H, D] and
  // weight_sum [..., R, H] (undefined: all ones) -> [..., R, D].
  torch::Tensor attention_output(const torch::Tensor& agg, const torch::Tensor& weight_sum);

  SftLayerOptions options_;
  WeightPacks packs_;
  torch::nn::Sequential proj_memory_{nullptr};
  // proj_memory.0: [D, D_e + 2D], columns [E | x_j | x_i]
  PackedLinear memory_linear_{nullptr};
  torch::nn::LayerNorm memory_norm_{nullptr};  // proj_memory.1
  torch::nn::Sequential proj_edge_{nullptr};   // only with update_edge
  PackedLinear edge_linear_{nullptr};          // proj_edge.0
  torch::nn::LayerNorm edge_norm_{nullptr};    // proj_edge.1
  torch::nn::LayerNorm norm_edge_{nullptr};
  MultiheadAttention multihead_attn_{nullptr};
  PackedLinear linear1_{nullptr};
  torch::nn::Dropout dropout_{nullptr};
  PackedLinear linear2_{nullptr};
  torch::nn::LayerNorm norm2_{nullptr};
  torch::nn::LayerNorm norm3_{nullptr};
  torch::nn::Dropout dropout2_{nullptr};
  torch::nn::Dropout dropout3_{nullptr};
};
TORCH_MODULE(SftLayer);

}  // namespace jp::models
