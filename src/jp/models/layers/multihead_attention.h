// nn.MultiheadAttention (batch_first=False, no bias_kv, no zero_attn, kdim = vdim = embed_dim)
// with its packed parameters: `in_proj_weight` [3D, D] (rows q | k | v), `in_proj_bias` [3D],
// `out_proj` Linear(D, D). Same initialisation as PyTorch: xavier_uniform_ in_proj_weight,
// zero biases, default Linear init of out_proj.weight.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

#include "jp/models/layers/packed_linear.h"

namespace jp::models {

struct MultiheadAttentionOptions {
  MultiheadAttentionOptions(int64_t embed_dim, int64_t num_heads)
      : embed_dim_(embed_dim), num_heads_(num_heads) {}
  TORCH_ARG(int64_t, embed_dim);
  TORCH_ARG(int64_t, num_heads);
  TORCH_ARG(double, dropout) = 0.0;  // on the attention weights, train mode only
};

class MultiheadAttentionImpl : public torch::nn::Module {
 public:
  explicit MultiheadAttentionImpl(const MultiheadAttentionOptions& options);

  // The literal F.multi_head_attention_forward of torch 1.13 without masks (need_weights=False):
  // query [L, B, D], key = value [S, B, D] -> [L, B, D].
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& key,
                        const torch::Tensor& value);

  const MultiheadAttentionOptions& options() const { return options_; }
  int64_t head_dim() const { return options_.embed_dim() / options_.num_heads(); }

  torch::Tensor in_proj_weight;  // [3D, D]
  torch::Tensor in_proj_bias;    // [3D]
  PackedLinear out_proj{nullptr};

 private:
  MultiheadAttentionOptions options_;
};
TORCH_MODULE(MultiheadAttention);

}  // namespace jp::models
