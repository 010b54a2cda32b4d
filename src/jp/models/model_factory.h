// The registry from configuration to model: SIMPL's encoder with one of three decoders (MLP,
// Multi-MLP, Anchor Point Transformer), or the CVAE. All paper models come from here.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "jp/models/cvae/cvae_model.h"
#include "jp/models/motion_model.h"
#include "jp/models/simpl_options.h"

namespace jp::models {

enum class ModelKind { kSimpl, kCvae };
enum class DecoderKind { kMlp, kMultiMlp, kAnchorTransformer };

std::optional<ModelKind> parse_model_kind(std::string_view text);        // simpl | cvae
std::optional<DecoderKind> parse_decoder_kind(std::string_view text);    // mlp | multi_mlp | anchor
const char* to_string(ModelKind kind);
const char* to_string(DecoderKind kind);

struct ModelSpec {
  ModelKind kind = ModelKind::kSimpl;
  DecoderKind decoder = DecoderKind::kMlp;  // kSimpl only
  SimplOptions simpl;                       // encoder and decoder widths, K, horizon
  int64_t anchor_layers = 2;                // Anchor Point Transformer layers L
  int64_t latent_dim = 32;                  // CVAE D_B
  int64_t cvae_sft_layers = 2;              // CVAE SFT layers per stack
  bool mean_first = true;                   // CVAE inference: world 1 = prior mean
};

// Throws jp::ContractError on bad options.
std::shared_ptr<MotionModelImpl> make_model(const ModelSpec& spec);

}  // namespace jp::models
