// The Anchor Point Transformer decoder (paper Section IV-B, model (4)): K learnable anchors,
// made actor-specific and refined by L Transformer-decoder layers (self-attention across the K
// modes of an actor, cross-attention to the scene's fused actor tokens, FFN; each with a skip
// connection and post-LayerNorm), then the Multi-MLP heads (head k reads refined anchor k).
//
// The paper leaves open how the shared anchors A in R^{K x D} become actor-specific. Here the
// initial query of actor a, mode k is A_k + z_a (its fused token): without z_a every actor of a
// scene would send identical queries to identical keys and get identical outputs. The
// cross-attention of an actor sees only the actors of its own scene (key padding mask over the
// padded batch), never another scene's.
#pragma once

#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/dropout.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <vector>

#include "jp/models/decoders/multi_mlp_decoder.h"
#include "jp/models/decoders/trajectory_decoder.h"
#include "jp/models/layers/packed_linear.h"

namespace jp::models {

struct AnchorTransformerOptions {
  TORCH_ARG(int64_t, d_embed) = 128;
  TORCH_ARG(int64_t, num_modes) = 6;
  TORCH_ARG(int64_t, num_layers) = 2;  // L (paper: 2, ablation 1 / 2 / 3)
  TORCH_ARG(int64_t, num_heads) = 8;
  TORCH_ARG(int64_t, d_ffn) = 256;
  TORCH_ARG(double, dropout) = 0.1;
  TORCH_ARG(int64_t, pred_steps) = 60;
  TORCH_ARG(int64_t, bezier_order) = 7;
  TORCH_ARG(double, step_dt_s) = 0.1;
};

class AnchorDecoderLayerImpl : public torch::nn::Module {
 public:
  explicit AnchorDecoderLayerImpl(const AnchorTransformerOptions& options);

  // queries [M, K, D]; keys [B, N_max, D] (scene-padded actor tokens) with pad_mask [B, N_max]
  // (true = padding); scene_of_row / slot_of_row [M] place each actor in the padded batch.
  torch::Tensor forward(const torch::Tensor& queries, const torch::Tensor& keys,
                        const torch::Tensor& pad_mask, const torch::Tensor& scene_of_row,
                        const torch::Tensor& slot_of_row);

  torch::nn::MultiheadAttention self_attn{nullptr};
  torch::nn::MultiheadAttention cross_attn{nullptr};
  PackedLinear linear1{nullptr};
  PackedLinear linear2{nullptr};
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr}, norm3{nullptr};
  torch::nn::Dropout dropout{nullptr};
};
TORCH_MODULE(AnchorDecoderLayer);

class AnchorTransformerDecoderImpl : public TrajectoryDecoderImpl {
 public:
  explicit AnchorTransformerDecoderImpl(const AnchorTransformerOptions& options);

  ModelOutput forward(const EncoderOutput& encoded) override;

  const AnchorTransformerOptions& options() const { return options_; }

  torch::Tensor anchors;  // [K, D] learnable
  torch::nn::ModuleList layers{nullptr};
  MultiMlpDecoder multi_mlp{nullptr};

 private:
  AnchorTransformerOptions options_;
  std::vector<AnchorDecoderLayer> layers_;
};
TORCH_MODULE(AnchorTransformerDecoder);

}  // namespace jp::models
