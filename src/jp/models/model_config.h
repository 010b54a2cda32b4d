// The model section of a run configuration (`model.*` keys, architecture.md §2.7): the typed
// fields with their defaults, their one registration with a ConfigRegistry, their checks and
// the ModelSpec they define. The training configuration (train/train_config.h) embeds it, and
// inference reads it back from the configuration text a checkpoint stores
// (read_trained_model_config), so both use this one parser of the model keys.
#pragma once

#include <cstdint>
#include <string>

#include "jp/core/config_registry.h"
#include "jp/core/status.h"
#include "jp/models/model_factory.h"
#include "jp/models/simpl_options.h"

namespace jp::models {

struct ModelConfig {
  std::string kind = "simpl";     // architecture: simpl (SIMPL encoder + decoder) | cvae
  std::string decoder = "mlp";    // simpl: mlp | multi_mlp | anchor (Anchor Point Transformer)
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
  std::string fusion_path = "fused";  // reference | factorized | fused (training and inference)

  // Registers every `model.*` key (pointers into *this).
  void register_fields(ConfigRegistry& registry);
  // Names the first bad `model.*` key.
  Status validate() const;
  SimplOptions simpl_options() const;
  ModelSpec spec() const;
};

// `loss.kind` (simpl | scene | elbo): the objective a model was trained with. It belongs to the
// loss section, but it also tells inference what the model's K modes are: marginal modes
// (simpl) or joint worlds with scene probabilities (scene, elbo).
void register_loss_kind(ConfigRegistry& registry, std::string* loss_kind);
// loss.kind elbo goes with model.kind cvae and only with it.
Status check_loss_kind(const ModelConfig& model, const std::string& loss_kind);

// What inference needs from a stored run configuration.
struct TrainedModelConfig {
  ModelConfig model;
  std::string loss_kind = "simpl";
  // Trained to predict joint worlds directly (scene loss or ELBO).
  bool joint() const { return loss_kind != "simpl"; }
};

// The `model.*` keys and `loss.kind` of a run configuration's YAML text (the text a jointpred
// checkpoint stores); the other sections are skipped. Errors name `source` and the key.
Expected<TrainedModelConfig> read_trained_model_config(const std::string& text,
                                                       const std::string& source);

}  // namespace jp::models
