#include "jp/models/decoders/mlp_decoder.h"

#include <ATen/ATen.h>

#include "jp/core/check.h"
#include "jp/models/decoders/bezier.h"
#include "jp/models/layers/mlp.h"

namespace jp::models {

MlpDecoderImpl::MlpDecoderImpl(const MlpDecoderOptions& options) : options_(options) {
  const int64_t d = options.d_embed();
  const int64_t dim_mm = d * options.num_modes();
  multihead_proj = register_module("multihead_proj", make_mlp({d, dim_mm / 2, dim_mm}));
  cls = register_module("cls", make_mlp({d, d, d}, /*final_out=*/1));
  reg = register_module("reg", make_mlp({d, d, d}, /*final_out=*/2 * (options.bezier_order() + 1)));
  const auto basis = bezier_basis(options.bezier_order(), options.pred_steps());
  position_f64_ = basis.position;
  derivative_f64_ = basis.derivative;
}

const torch::Tensor& MlpDecoderImpl::cached(const torch::Tensor& master, torch::Tensor& cache,
                                            const torch::Tensor& like) {
  if (!cache.defined() || cache.device() != like.device() ||
      cache.scalar_type() != like.scalar_type()) {
    // float64 -> float32 on the CPU first: the same rounding as the reference's torch.Tensor().
    cache = master.to(like.scalar_type()).to(like.device());
  }
  return cache;
}

const torch::Tensor& MlpDecoderImpl::position_basis(const torch::Tensor& like) {
  return cached(position_f64_, position_cache_, like);
}

const torch::Tensor& MlpDecoderImpl::derivative_basis(const torch::Tensor& like) {
  return cached(derivative_f64_, derivative_cache_, like);
}

ModelOutput MlpDecoderImpl::forward(const EncoderOutput& encoded) {
  torch::Tensor logits;
  auto out = decode(encoded.actors, &logits);
  out.num_actors = encoded.num_actors;
  set_pooled_scene_scores(out, logits);
  return out;
}

ModelOutput MlpDecoderImpl::decode(const torch::Tensor& actor_embed, torch::Tensor* logits) {
  const int64_t d = options_.d_embed();
  const int64_t modes = options_.num_modes();
  const int64_t points = options_.bezier_order() + 1;
  JP_CHECK(actor_embed.dim() == 2 && actor_embed.size(1) == d, "MlpDecoder: embed must be [M, ",
           d, "], got ", actor_embed.sizes());
  // LN over all K*D features, then mode-major view (§8A.7).
  auto embed = mlp_forward(multihead_proj, actor_embed).view({-1, modes, d}).permute({1, 0, 2});
  ModelOutput out;
  auto mode_logits = cls->forward(embed).view({modes, -1}).permute({1, 0});
  out.probs = mode_logits.softmax(/*dim=*/1);
  if (logits != nullptr) *logits = mode_logits;
  auto param = reg->forward(embed).view({modes, -1, points, 2}).permute({1, 0, 2, 3});
  out.trajectories = at::matmul(position_basis(param), param);  // [M, K, T, 2]
  out.velocities = at::matmul(derivative_basis(param), at::diff(param, 1, /*dim=*/2)) /
                   (static_cast<double>(options_.pred_steps()) * options_.step_dt_s());
  out.control_points = param;
  return out;
}

}  // namespace jp::models
