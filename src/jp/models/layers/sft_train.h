// The pair part of one SFT layer as one autograd function: the training path of the fused SFT
// (FusionPath::kFused under autograd). The maths are those of SftLayer::forward_factorized
// (architecture.md §4), receiver-major, pair row t = j * N + i:
//   memory[j, i] = relu(LN_m(W_e E[j, i] + recv[j] + send[i]))             (recv = W_s x_j + b,
//                                                                           send = W_t x_i)
//   edge'[j, i]  = LN_e(E[j, i] + relu(LN_g(W_pe memory[j, i] + b_pe)))    (rows j < edge_rows)
//   a[j, h, :]   = softmax_i(qk[j, h] . memory[j, i]) * mask[j, h, :]      (mask: attention
//                                                                           dropout, optional)
//   agg[j, h]    = sum_i a[j, h, i] memory[j, i],  weight_sum[j, h] = sum_i a[j, h, i]
// ATen's autograd would keep about eight [N, N, D] tensors per layer and run each step as its
// own pass over memory. Here the forward runs the N x N chain in row tiles (the packed GEMM, fused
// LayerNorm and attention kernels, layers/sft_train_kernels.h) and keeps only the normalised rows
// of the two LayerNorms (and 1 / std); the backward recomputes memory tile by tile and runs the
// attention's backward and LayerNorm backward fused with the ReLU masks and the parameter-
// gradient sums, with the weight gradients and the edge input's gradient as single GEMMs.
#pragma once

#include <torch/types.h>

#include <cstdint>

namespace jp::models {

struct SftPairWeights {
  torch::Tensor w_mem;      // [D, D_e] W_e (the edge columns of proj_memory.0's weight)
  torch::Tensor mem_gamma;  // [D] proj_memory.1
  torch::Tensor mem_beta;
  // The edge update; undefined when the layer does not update edges.
  torch::Tensor w_edge;     // [D_e, D] proj_edge.0
  torch::Tensor edge_bias;  // [D_e]
  torch::Tensor g_gamma;    // [D_e] proj_edge.1
  torch::Tensor g_beta;
  torch::Tensor e_gamma;  // [D_e] norm_edge
  torch::Tensor e_beta;
  double eps = 1e-5;
};

struct SftPairOutput {
  torch::Tensor agg;         // [R, H, D]
  torch::Tensor weight_sum;  // [R, H] with a mask, else undefined
  torch::Tensor edge;        // [edge_rows, N, D_e], undefined when edge_rows == 0
};

// True when sft_pair_train() takes this edge input, these weights and head count: CPU float32,
// D and D_e % 16 == 0 and <= 1024, 8 heads (one vector of head scores per memory row), no
// autocast (the other inputs must be CPU float32 too).
bool sft_pair_train_applies(const torch::Tensor& edge, const SftPairWeights& w, int64_t heads);

// edge [R, N, D_e] (receiver rows 0..R-1 of the layer's edge input), recv [R, D], send [N, D],
// qk [R, H, D] (the head-folded query), mask [R, H, N] (dropout kept / (1 - p)) or undefined;
// edge_rows <= R rows of updated edges (0 when the layer updates none).
SftPairOutput sft_pair_train(const torch::Tensor& edge, const torch::Tensor& recv,
                             const torch::Tensor& send, const torch::Tensor& qk,
                             const torch::Tensor& mask, const SftPairWeights& w, int64_t edge_rows);

// The RPE embedding relu(LN(W rpe + b)) (proj_rpe_scene) of one scene for training, receiver-
// major: rpe [C, N(i), N(j)] as the batch holds it -> [N(j), N(i), D_e], the first SFT layer's
// edge input. One autograd function: fused rows forward (keeping the normalised rows), fused
// LayerNorm / ReLU backward, the weight gradient as one product. No gradient for rpe (data).
struct RpeEmbeddingWeights {
  torch::Tensor weight;  // [D_e, C]
  torch::Tensor bias;    // [D_e]
  torch::Tensor gamma;   // [D_e]
  torch::Tensor beta;
  double eps = 1e-5;
};
// CPU float32, D_e % 16 == 0 and <= 1024, rpe without a gradient, no autocast.
bool rpe_embedding_train_applies(const torch::Tensor& rpe, const RpeEmbeddingWeights& w);
torch::Tensor rpe_embedding_train(const torch::Tensor& rpe, const RpeEmbeddingWeights& w);

}  // namespace jp::models
