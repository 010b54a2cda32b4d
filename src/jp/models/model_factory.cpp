#include "jp/models/model_factory.h"

#include "jp/core/check.h"
#include "jp/models/decoders/anchor_transformer_decoder.h"
#include "jp/models/decoders/multi_mlp_decoder.h"
#include "jp/models/simpl/simpl_model.h"

namespace jp::models {

std::shared_ptr<MotionModelImpl> make_model(const ModelConfig& spec) {
  const SimplOptions s = spec.simpl_options();
  s.validate();
  JP_CHECK(spec.kind != ModelKind::kCvae || spec.decoder == DecoderKind::kMlp,
           "make_model: the CVAE has its own decoder (model.decoder mlp)");
  if (spec.kind == ModelKind::kCvae) {
    return std::make_shared<CvaeModelImpl>(CvaeOptions()
                                               .simpl(s)
                                               .latent_dim(spec.latent_dim)
                                               .sft_layers(spec.cvae_sft_layers)
                                               .mean_first(spec.mean_first));
  }
  switch (spec.decoder) {
    case DecoderKind::kMlp:
      return std::make_shared<SimplModelImpl>(s);
    case DecoderKind::kMultiMlp:
      return std::make_shared<SimplModelImpl>(
          s, std::make_shared<MultiMlpDecoderImpl>(MultiMlpDecoderOptions()
                                                       .d_embed(s.d_embed())
                                                       .num_modes(s.num_modes())
                                                       .pred_steps(s.pred_steps())
                                                       .bezier_order(s.bezier_order())
                                                       .step_dt_s(s.step_dt_s())));
    case DecoderKind::kAnchorTransformer:
      return std::make_shared<SimplModelImpl>(
          s, std::make_shared<AnchorTransformerDecoderImpl>(AnchorTransformerOptions()
                                                                .d_embed(s.d_embed())
                                                                .num_modes(s.num_modes())
                                                                .num_layers(spec.anchor_layers)
                                                                .num_heads(s.n_scene_head())
                                                                .d_ffn(2 * s.d_embed())
                                                                .dropout(s.dropout())
                                                                .pred_steps(s.pred_steps())
                                                                .bezier_order(s.bezier_order())
                                                                .step_dt_s(s.step_dt_s())));
  }
  JP_CHECK(false, "make_model: unknown decoder");
  return nullptr;
}

}  // namespace jp::models
