#include "jp/models/layers/multihead_attention.h"

#include <torch/nn/init.h>

#include <cmath>

#include "jp/core/check.h"

namespace jp::models {

MultiheadAttentionImpl::MultiheadAttentionImpl(const MultiheadAttentionOptions& options)
    : options_(options) {
  const int64_t dim = options.embed_dim();
  JP_CHECK(options.num_heads() > 0 && dim % options.num_heads() == 0,
           "MultiheadAttention: embed_dim ", dim, " not divisible by num_heads ",
           options.num_heads());
  in_proj_weight = register_parameter("in_proj_weight", torch::empty({3 * dim, dim}));
  in_proj_bias = register_parameter("in_proj_bias", torch::empty({3 * dim}));
  out_proj = register_module("out_proj", PackedLinear(dim, dim));
  torch::NoGradGuard no_grad;
  torch::nn::init::xavier_uniform_(in_proj_weight);
  in_proj_bias.zero_();
  out_proj->bias.zero_();
}

torch::Tensor MultiheadAttentionImpl::forward(const torch::Tensor& query, const torch::Tensor& key,
                                              const torch::Tensor& value) {
  const int64_t dim = options_.embed_dim();
  const int64_t heads = options_.num_heads();
  const int64_t hd = head_dim();
  const int64_t tgt_len = query.size(0);
  const int64_t bsz = query.size(1);
  const int64_t src_len = key.size(0);
  auto w = in_proj_weight.split(dim, 0);
  auto b = in_proj_bias.split(dim, 0);
  auto q = torch::nn::functional::linear(query, w[0], b[0]);
  auto k = torch::nn::functional::linear(key, w[1], b[1]);
  auto v = torch::nn::functional::linear(value, w[2], b[2]);
  q = q.contiguous().view({tgt_len, bsz * heads, hd}).transpose(0, 1);  // [B*H, L, hd]
  k = k.contiguous().view({src_len, bsz * heads, hd}).transpose(0, 1);  // [B*H, S, hd]
  v = v.contiguous().view({src_len, bsz * heads, hd}).transpose(0, 1);  // [B*H, S, hd]
  q = q / std::sqrt(static_cast<double>(hd));
  auto attn = torch::bmm(q, k.transpose(-2, -1)).softmax(-1);  // [B*H, L, S]
  if (is_training() && options_.dropout() > 0.0) {
    attn = torch::dropout(attn, options_.dropout(), /*train=*/true);
  }
  auto out = torch::bmm(attn, v);  // [B*H, L, hd]
  out = out.transpose(0, 1).contiguous().view({tgt_len * bsz, dim});
  out = out_proj(out);
  return out.view({tgt_len, bsz, dim});
}

}  // namespace jp::models
