#include "jp/models/decoders/anchor_transformer_decoder.h"

#include <torch/torch.h>

#include <algorithm>

#include "jp/core/check.h"

namespace jp::models {

namespace {

torch::nn::LayerNorm make_norm(int64_t d) {
  return torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).eps(1e-5));
}

}  // namespace

AnchorDecoderLayerImpl::AnchorDecoderLayerImpl(const AnchorTransformerOptions& o) {
  const auto attn = torch::nn::MultiheadAttentionOptions(o.d_embed(), o.num_heads()).dropout(o.dropout());
  self_attn = register_module("self_attn", torch::nn::MultiheadAttention(attn));
  cross_attn = register_module("cross_attn", torch::nn::MultiheadAttention(attn));
  linear1 = register_module("linear1", PackedLinear(o.d_embed(), o.d_ffn()));
  linear2 = register_module("linear2", PackedLinear(o.d_ffn(), o.d_embed()));
  norm1 = register_module("norm1", make_norm(o.d_embed()));
  norm2 = register_module("norm2", make_norm(o.d_embed()));
  norm3 = register_module("norm3", make_norm(o.d_embed()));
  dropout = register_module("dropout", torch::nn::Dropout(o.dropout()));
}

torch::Tensor AnchorDecoderLayerImpl::forward(const torch::Tensor& queries,
                                              const torch::Tensor& keys,
                                              const torch::Tensor& pad_mask,
                                              const torch::Tensor& scene_of_row,
                                              const torch::Tensor& slot_of_row) {
  const int64_t modes = queries.size(1);
  const int64_t d = queries.size(2);
  // Self-attention across the K modes of each actor: sequence K, batch M.
  auto q = queries.transpose(0, 1);  // [K, M, D]
  auto self_out = std::get<0>(self_attn->forward(q, q, q, /*key_padding_mask=*/{}, /*need_weights=*/false));
  q = norm1(q + dropout(self_out)).transpose(0, 1);  // [M, K, D]

  // Cross-attention to the actors of the same scene: the queries of scene b (N_max x K of them,
  // padded) attend to its N_max padded actor tokens.
  const int64_t scenes = keys.size(0);
  const int64_t slots = keys.size(1);
  auto padded = torch::zeros({scenes, slots, modes, d}, q.options())
                    .index_put({scene_of_row, slot_of_row}, q);
  auto query_seq = padded.view({scenes, slots * modes, d}).transpose(0, 1);  // [N_max K, B, D]
  auto key_seq = keys.transpose(0, 1);                                       // [N_max, B, D]
  auto cross_out = std::get<0>(
      cross_attn->forward(query_seq, key_seq, key_seq, pad_mask, /*need_weights=*/false));
  cross_out = cross_out.transpose(0, 1).reshape({scenes, slots, modes, d})
                  .index({scene_of_row, slot_of_row});  // [M, K, D]
  q = norm2(q + dropout(cross_out));

  auto ffn = linear2(dropout(linear1(q).relu()));
  return norm3(q + dropout(ffn));
}

AnchorTransformerDecoderImpl::AnchorTransformerDecoderImpl(const AnchorTransformerOptions& o)
    : options_(o) {
  JP_CHECK(o.num_layers() >= 1, "AnchorTransformerDecoder: num_layers must be >= 1");
  JP_CHECK(o.num_heads() >= 1 && o.d_embed() % o.num_heads() == 0,
           "AnchorTransformerDecoder: d_embed ", o.d_embed(), " not divisible by num_heads ",
           o.num_heads());
  // Anchors start like embedding vectors (N(0, 1) scaled to the LayerNormed token scale).
  anchors = register_parameter("anchors", torch::randn({o.num_modes(), o.d_embed()}));
  layers = register_module("layers", torch::nn::ModuleList());
  for (int64_t l = 0; l < o.num_layers(); ++l) {
    AnchorDecoderLayer layer(o);
    layers->push_back(layer);
    layers_.push_back(layer);
  }
  multi_mlp = register_module("multi_mlp", MultiMlpDecoder(MultiMlpDecoderOptions()
                                                               .d_embed(o.d_embed())
                                                               .num_modes(o.num_modes())
                                                               .pred_steps(o.pred_steps())
                                                               .bezier_order(o.bezier_order())
                                                               .step_dt_s(o.step_dt_s())));
}

ModelOutput AnchorTransformerDecoderImpl::forward(const EncoderOutput& encoded) {
  const auto& tokens = encoded.actors;  // [M, D]
  const int64_t d = options_.d_embed();
  JP_CHECK(tokens.dim() == 2 && tokens.size(1) == d, "AnchorTransformerDecoder: tokens must be [M, ",
           d, "], got ", tokens.sizes());
  const auto& counts = encoded.num_actors;
  const int64_t scenes = static_cast<int64_t>(counts.size());
  const int64_t slots = *std::max_element(counts.begin(), counts.end());
  std::vector<int64_t> scene_idx, slot_idx;
  for (int64_t b = 0; b < scenes; ++b) {
    for (int64_t i = 0; i < counts[static_cast<size_t>(b)]; ++i) {
      scene_idx.push_back(b);
      slot_idx.push_back(i);
    }
  }
  const auto device = tokens.device();
  const auto scene_of_row = torch::tensor(scene_idx, torch::kLong).to(device);
  const auto slot_of_row = torch::tensor(slot_idx, torch::kLong).to(device);
  auto keys = torch::zeros({scenes, slots, d}, tokens.options())
                  .index_put({scene_of_row, slot_of_row}, tokens);
  auto pad_mask = torch::ones({scenes, slots}, tokens.options().dtype(torch::kBool))
                      .index_put({scene_of_row, slot_of_row},
                                 torch::zeros({1}, tokens.options().dtype(torch::kBool)));

  auto q = anchors.unsqueeze(0) + tokens.unsqueeze(1);  // [M, K, D]: A_k + z_a
  for (auto& layer : layers_) q = layer(q, keys, pad_mask, scene_of_row, slot_of_row);

  torch::Tensor logits;
  auto out = multi_mlp->decode_modes(q, &logits);
  out.num_actors = counts;
  set_pooled_scene_scores(out, logits);
  return out;
}

}  // namespace jp::models
