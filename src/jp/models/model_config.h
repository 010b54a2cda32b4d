// The model section of a run configuration (`model.*` keys, architecture.md §2.7): the typed
// fields with their defaults, their one registration with a ConfigRegistry, and their checks.
// make_model (model_factory.h) builds the model it describes. The training configuration
// (train/train_config.h) embeds it, and inference reads it back from the configuration text a
// checkpoint stores (read_trained_model_config), so both use this one parser of the model keys.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "jp/core/config_registry.h"
#include "jp/core/enum_names.h"
#include "jp/core/status.h"
#include "jp/models/simpl_options.h"

namespace jp::models {

enum class ModelKind { kSimpl, kCvae };
enum class DecoderKind { kMlp, kMultiMlp, kAnchorTransformer };
inline constexpr EnumName<ModelKind> kModelKindNames[] = {{ModelKind::kSimpl, "simpl"},
                                                          {ModelKind::kCvae, "cvae"}};
inline constexpr EnumName<DecoderKind> kDecoderKindNames[] = {
    {DecoderKind::kMlp, "mlp"},
    {DecoderKind::kMultiMlp, "multi_mlp"},
    {DecoderKind::kAnchorTransformer, "anchor"}};
inline std::optional<ModelKind> parse_model_kind(std::string_view text) {
  return parse_enum<ModelKind>(kModelKindNames, text);
}
inline std::optional<DecoderKind> parse_decoder_kind(std::string_view text) {
  return parse_enum<DecoderKind>(kDecoderKindNames, text);
}
inline const char* to_string(ModelKind kind) { return enum_name<ModelKind>(kModelKindNames, kind); }
inline const char* to_string(DecoderKind kind) {
  return enum_name<DecoderKind>(kDecoderKindNames, kind);
}

// `loss.kind`: the objective a model is trained with. It belongs to the loss section (losses/
// uses this enum), but it also tells inference what the model's K modes are: marginal modes
// (simpl) or joint worlds with scene probabilities (scene, elbo).
enum class LossKind {
  kSimpl,  // SIMPL's marginal WTA loss (model (1); worlds by recombination)
  kScene,  // scene-level WTA loss (models (2)-(4); worlds = the scene modes)
  kElbo,   // the CVAE's ELBO (models (5), (6))
};
inline constexpr EnumName<LossKind> kLossKindNames[] = {
    {LossKind::kSimpl, "simpl"}, {LossKind::kScene, "scene"}, {LossKind::kElbo, "elbo"}};
inline std::optional<LossKind> parse_loss_kind(std::string_view text) {
  return parse_enum<LossKind>(kLossKindNames, text);
}
inline const char* to_string(LossKind kind) { return enum_name<LossKind>(kLossKindNames, kind); }

struct ModelConfig {
  ModelKind kind = ModelKind::kSimpl;     // architecture: SIMPL encoder + decoder, or the CVAE
  DecoderKind decoder = DecoderKind::kMlp;  // SIMPL's decoder (kAnchorTransformer: APT)
  int64_t anchor_layers = 2;      // Anchor Point Transformer layers L
  int64_t latent_dim = 32;        // CVAE latent width D_B
  int64_t cvae_sft_layers = 2;    // CVAE SFT layers per stack (prior, posterior, decoder)
  bool mean_first = true;         // CVAE inference: world 1 decodes the prior mean
  int64_t d_embed = 128;          // token width D (actor, lane, edge and fusion widths)
  int64_t n_scene_layer = 4;      // SFT layers
  int64_t n_scene_head = 8;       // attention heads
  int64_t n_fpn_scale = 4;        // ActorNet FPN scales (group widths 32, 64, ... 2^(4+n))
  double dropout = 0.1;           // SFT dropout (train mode)
  int64_t num_modes = 6;          // K
  int64_t pred_steps = 60;        // T, future steps at 10 Hz
  int64_t bezier_order = 7;       // control points - 1
  FusionPath fusion_path = FusionPath::kFused;  // SFT evaluation (training and inference)

  // Registers every `model.*` key (pointers into *this).
  void register_fields(ConfigRegistry& registry);
  // Names the first bad `model.*` key.
  Status validate() const;
  // The encoder's options (the CVAE's too).
  SimplOptions simpl_options() const;
  // "simpl/mlp", "simpl/anchor", "cvae" (logs and messages).
  std::string architecture() const;
};

void register_loss_kind(ConfigRegistry& registry, LossKind* loss_kind);
// loss.kind elbo goes with model.kind cvae and only with it.
Status check_loss_kind(const ModelConfig& model, LossKind loss_kind);

// What inference needs from a stored run configuration.
struct TrainedModelConfig {
  ModelConfig model;
  LossKind loss_kind = LossKind::kSimpl;
  // Trained to predict joint worlds directly (scene loss or ELBO).
  bool joint() const { return loss_kind != LossKind::kSimpl; }
};

// The `model.*` keys and `loss.kind` of a run configuration's YAML text (the text a jointpred
// checkpoint stores); the other sections are skipped. Errors name `source` and the key.
Expected<TrainedModelConfig> read_trained_model_config(const std::string& text,
                                                       const std::string& source);

}  // namespace jp::models
