#include "jp/models/simpl_options.h"

#include "jp/core/check.h"

namespace jp::models {

bool parse_fusion_path(const std::string& text, FusionPath* path) {
  const auto parsed = parse_enum<FusionPath>(kFusionPathNames, text);
  if (parsed) *path = *parsed;
  return parsed.has_value();
}

const char* to_string(FusionPath path) { return enum_name<FusionPath>(kFusionPathNames, path); }

void SimplOptions::validate() const {
  auto positive = [](int64_t value, const char* name) {
    JP_CHECK(value > 0, "SimplOptions.", name, " must be positive, got ", value);
  };
  positive(actor_channels_, "actor_channels");
  positive(actor_steps_, "actor_steps");
  positive(lane_channels_, "lane_channels");
  positive(lane_nodes_, "lane_nodes");
  positive(rpe_channels_, "rpe_channels");
  positive(d_actor_, "d_actor");
  positive(n_fpn_scale_, "n_fpn_scale");
  positive(d_lane_, "d_lane");
  positive(d_rpe_, "d_rpe");
  positive(d_embed_, "d_embed");
  positive(n_scene_layer_, "n_scene_layer");
  positive(n_scene_head_, "n_scene_head");
  positive(num_modes_, "num_modes");
  positive(pred_steps_, "pred_steps");
  positive(bezier_order_, "bezier_order");
  JP_CHECK(d_embed_ % n_scene_head_ == 0, "SimplOptions.n_scene_head (", n_scene_head_,
           ") must divide d_embed (", d_embed_, ")");
  JP_CHECK(d_embed_ * num_modes_ % 2 == 0, "SimplOptions.num_modes: d_embed * num_modes must be even");
  // The FPN halves the length n_fpn_scale - 1 times and upsamples back by exact factors of 2
  // (the reference crashes otherwise, §1.10).
  const int64_t factor = int64_t{1} << (n_fpn_scale_ - 1);
  JP_CHECK(actor_steps_ % factor == 0, "SimplOptions.actor_steps (", actor_steps_,
           ") must be divisible by 2^(n_fpn_scale - 1) = ", factor);
  JP_CHECK(dropout_ >= 0.0 && dropout_ < 1.0, "SimplOptions.dropout must be in [0, 1), got ",
           dropout_);
  JP_CHECK(step_dt_s_ > 0.0, "SimplOptions.step_dt_s must be positive");
  JP_CHECK(fusion_tile_rows_ >= 0, "SimplOptions.fusion_tile_rows must be >= 0");
  JP_CHECK(pred_steps_ >= 2, "SimplOptions.pred_steps must be >= 2 (Bezier sampling)");
}

}  // namespace jp::models
