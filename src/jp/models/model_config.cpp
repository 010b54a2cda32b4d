#include "jp/models/model_config.h"

#include "jp/av2/types.h"
#include "jp/core/check.h"

namespace jp::models {

void ModelConfig::register_fields(ConfigRegistry& r) {
  // The limits are what the architecture and this machine class can take (a width of 1e11 would
  // ask for terabytes before failing in LibTorch).
  r.add_enum<ModelKind>("model.kind", "architecture", &kind, kModelKindNames);
  r.add_enum<DecoderKind>("model.decoder", "decoder of the SIMPL architecture", &decoder,
                          kDecoderKindNames);
  r.add("model.anchor_layers", "Anchor Point Transformer layers", &anchor_layers).in(1, 64);
  r.add("model.latent_dim", "CVAE latent width D_B", &latent_dim).in(1, 4096);
  r.add("model.cvae_sft_layers", "CVAE SFT layers per stack", &cvae_sft_layers).in(1, 64);
  r.add("model.mean_first", "CVAE: world 1 decodes the prior mean", &mean_first);
  r.add("model.d_embed", "token width D", &d_embed).in(2, 4096);
  r.add("model.n_scene_layer", "SFT layers", &n_scene_layer).in(1, 64);
  r.add("model.n_scene_head", "attention heads", &n_scene_head).in(1, 256);
  // The FPN halves the history n_fpn_scale - 1 times: 2^(n_fpn_scale - 1) must divide it.
  r.add("model.n_fpn_scale", "ActorNet FPN scales (widths 32, 64, 128, 256 at 4, the reference)",
        &n_fpn_scale)
      .in(1, 5);
  r.add("model.dropout", "SFT dropout", &dropout).check([](double p) -> Status {
    if (p >= 0.0 && p < 1.0) return {};
    return Error("must be in [0, 1), got " + format_config_number(p));
  });
  r.add("model.num_modes", "modes K", &num_modes).in(1, 64);
  // AV2 scenarios have 60 future steps (6 s at 10 Hz): the model cannot predict more.
  r.add("model.pred_steps", "future steps T at 10 Hz", &pred_steps).in(1, av2::kNumFutureSteps);
  r.add("model.bezier_order", "Bezier order of the decoder", &bezier_order).in(1, 32);
  r.add_enum<FusionPath>("model.fusion_path", "SFT evaluation path (training and inference)",
                         &fusion_path, kFusionPathNames);
}

Status ModelConfig::validate() const {
  // Each key's own checks (register_fields), named as in the configuration, before any layer is
  // built; then what involves several keys.
  ModelConfig copy = *this;
  ConfigRegistry registry;
  copy.register_fields(registry);
  JP_RETURN_IF_ERROR(registry.validate());
  if (d_embed % n_scene_head != 0) {
    return Error("model.n_scene_head (" + std::to_string(n_scene_head) +
                 ") must divide model.d_embed (" + std::to_string(d_embed) + ")");
  }
  try {
    simpl_options().validate();
  } catch (const ContractError& e) {
    return Error(std::string("model: ") + e.what());
  }
  if (kind == ModelKind::kCvae && decoder != DecoderKind::kMlp) {
    return Error("model.decoder applies to model.kind simpl only (the CVAE has its own decoder)");
  }
  return {};
}

SimplOptions ModelConfig::simpl_options() const {
  SimplOptions o;
  o.d_actor(d_embed).d_lane(d_embed).d_rpe(d_embed).d_embed(d_embed);
  o.n_scene_layer(n_scene_layer).n_scene_head(n_scene_head).dropout(dropout);
  o.n_fpn_scale(n_fpn_scale);
  o.num_modes(num_modes).pred_steps(pred_steps).bezier_order(bezier_order);
  o.fusion_path(fusion_path);
  return o;
}

std::string ModelConfig::architecture() const {
  if (kind == ModelKind::kCvae) return to_string(kind);
  return std::string(to_string(kind)) + "/" + to_string(decoder);
}

void register_loss_kind(ConfigRegistry& registry, LossKind* loss_kind) {
  registry.add_enum<LossKind>("loss.kind", "training loss", loss_kind, kLossKindNames);
}

Status check_loss_kind(const ModelConfig& model, LossKind loss_kind) {
  if ((model.kind == ModelKind::kCvae) != (loss_kind == LossKind::kElbo)) {
    return Error("loss.kind elbo goes with model.kind cvae and only with it (model.kind " +
                 std::string(to_string(model.kind)) + ", loss.kind " + to_string(loss_kind) +
                 ")");
  }
  return {};
}

Expected<TrainedModelConfig> read_trained_model_config(const std::string& text,
                                                       const std::string& source) {
  TrainedModelConfig config;
  ConfigRegistry registry;
  config.model.register_fields(registry);
  register_loss_kind(registry, &config.loss_kind);
  JP_RETURN_IF_ERROR(registry.load_yaml_text(text, source, [](std::string_view key) {
    return key.rfind("model.", 0) == 0 || key == "loss.kind";
  }));
  Status valid = config.model.validate();
  if (valid) valid = check_loss_kind(config.model, config.loss_kind);
  if (!valid) return Error(source + ": " + valid.message());
  return config;
}

}  // namespace jp::models
