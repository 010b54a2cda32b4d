#include "jp/models/model_config.h"

#include "jp/av2/types.h"
#include "jp/core/check.h"

namespace jp::models {

void ModelConfig::register_fields(ConfigRegistry& r) {
  r.add_choice("model.kind", "architecture", &kind, {"simpl", "cvae"});
  r.add_choice("model.decoder", "decoder of the SIMPL architecture", &decoder,
               {"mlp", "multi_mlp", "anchor"});
  r.add("model.anchor_layers", "Anchor Point Transformer layers", &anchor_layers);
  r.add("model.latent_dim", "CVAE latent width D_B", &latent_dim);
  r.add("model.cvae_sft_layers", "CVAE SFT layers per stack", &cvae_sft_layers);
  r.add("model.mean_first", "CVAE: world 1 decodes the prior mean", &mean_first);
  r.add("model.d_embed", "token width D", &d_embed);
  r.add("model.n_scene_layer", "SFT layers", &n_scene_layer);
  r.add("model.n_scene_head", "attention heads", &n_scene_head);
  r.add("model.n_fpn_scale", "ActorNet FPN scales (widths 32, 64, 128, 256 at 4, the reference)",
        &n_fpn_scale);
  r.add("model.dropout", "SFT dropout", &dropout);
  r.add("model.num_modes", "modes K", &num_modes);
  r.add("model.pred_steps", "future steps T at 10 Hz", &pred_steps);
  r.add("model.bezier_order", "Bezier order of the decoder", &bezier_order);
  r.add_choice("model.fusion_path", "SFT evaluation path (training and inference)", &fusion_path,
               {"reference", "factorized", "fused"});
}

Status ModelConfig::validate() const {
  // Named as in the configuration, before any layer is built.
  JP_RETURN_IF_ERROR(in_range("model.d_embed", d_embed, 2, 4096));
  JP_RETURN_IF_ERROR(in_range("model.n_scene_layer", n_scene_layer, 1, 64));
  JP_RETURN_IF_ERROR(in_range("model.n_scene_head", n_scene_head, 1, 256));
  if (d_embed % n_scene_head != 0) {
    return Error("model.n_scene_head (" + std::to_string(n_scene_head) +
                 ") must divide model.d_embed (" + std::to_string(d_embed) + ")");
  }
  // The FPN halves the history n_fpn_scale - 1 times: 2^(n_fpn_scale - 1) must divide it.
  JP_RETURN_IF_ERROR(in_range("model.n_fpn_scale", n_fpn_scale, 1, 5));
  JP_RETURN_IF_ERROR(in_range("model.num_modes", num_modes, 1, 64));
  // AV2 scenarios have 60 future steps (6 s at 10 Hz): the model cannot predict more.
  JP_RETURN_IF_ERROR(in_range("model.pred_steps", pred_steps, 1, av2::kNumFutureSteps));
  JP_RETURN_IF_ERROR(in_range("model.bezier_order", bezier_order, 1, 32));
  if (!(dropout >= 0.0 && dropout < 1.0)) {
    return Error("model.dropout must be in [0, 1), got " + std::to_string(dropout));
  }
  JP_RETURN_IF_ERROR(in_range("model.anchor_layers", anchor_layers, 1, 64));
  JP_RETURN_IF_ERROR(in_range("model.latent_dim", latent_dim, 1, 4096));
  JP_RETURN_IF_ERROR(in_range("model.cvae_sft_layers", cvae_sft_layers, 1, 64));
  try {
    simpl_options().validate();
    if (kind == "cvae") spec().simpl.validate();
  } catch (const ContractError& e) {
    return Error(std::string("model: ") + e.what());
  }
  if (kind == "cvae" && decoder != "mlp") {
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
  FusionPath path = FusionPath::kFused;
  parse_fusion_path(fusion_path, &path);
  o.fusion_path(path);
  return o;
}

ModelSpec ModelConfig::spec() const {
  ModelSpec out;
  out.kind = parse_model_kind(kind).value_or(ModelKind::kSimpl);
  out.decoder = parse_decoder_kind(decoder).value_or(DecoderKind::kMlp);
  out.simpl = simpl_options();
  out.anchor_layers = anchor_layers;
  out.latent_dim = latent_dim;
  out.cvae_sft_layers = cvae_sft_layers;
  out.mean_first = mean_first;
  return out;
}

void register_loss_kind(ConfigRegistry& registry, std::string* loss_kind) {
  registry.add_choice("loss.kind", "training loss", loss_kind, {"simpl", "scene", "elbo"});
}

Status check_loss_kind(const ModelConfig& model, const std::string& loss_kind) {
  if ((model.kind == "cvae") != (loss_kind == "elbo")) {
    return Error("loss.kind elbo goes with model.kind cvae and only with it (model.kind " +
                 model.kind + ", loss.kind " + loss_kind + ")");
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
