#include "jp/models/decoders/multi_mlp_decoder.h"

#include <ATen/ATen.h>
#include <torch/nn/module.h>

#include "jp/core/check.h"
#include "jp/models/decoders/bezier.h"
#include "jp/models/layers/mlp.h"

namespace jp::models {

namespace {

// A module holding one head's three MLPs under the names proj / cls / reg.
class HeadModule : public torch::nn::Module {
 public:
  HeadModule(int64_t d, int64_t points) {
    proj = register_module("proj", make_mlp({d, d}));
    cls = register_module("cls", make_mlp({d, d, d}, /*final_out=*/1));
    reg = register_module("reg", make_mlp({d, d, d}, /*final_out=*/2 * points));
  }
  torch::nn::Sequential proj{nullptr}, cls{nullptr}, reg{nullptr};
};

}  // namespace

BezierTrajectories evaluate_bezier(const torch::Tensor& control_points,
                                   const torch::Tensor& position_basis,
                                   const torch::Tensor& derivative_basis, double horizon_s) {
  BezierTrajectories out;
  out.positions = at::matmul(position_basis, control_points);
  out.velocities =
      at::matmul(derivative_basis, at::diff(control_points, 1, /*dim=*/-2)) / horizon_s;
  return out;
}

MultiMlpDecoderImpl::MultiMlpDecoderImpl(const MultiMlpDecoderOptions& options)
    : options_(options) {
  JP_CHECK(options.num_modes() >= 1 && options.d_embed() >= 1, "MultiMlpDecoder: bad options");
  heads = register_module("heads", torch::nn::ModuleList());
  const int64_t points = options.bezier_order() + 1;
  for (int64_t k = 0; k < options.num_modes(); ++k) {
    auto head = std::make_shared<HeadModule>(options.d_embed(), points);
    heads->push_back(head);
    heads_.push_back({head->proj, head->cls, head->reg});
  }
  const auto basis = bezier_basis(options.bezier_order(), options.pred_steps());
  // Buffers, not parameters: they follow .to(device) and are not trained.
  position_ = register_buffer("position_basis", basis.position.to(torch::kFloat32));
  derivative_ = register_buffer("derivative_basis", basis.derivative.to(torch::kFloat32));
}

ModelOutput MultiMlpDecoderImpl::decode_modes(const torch::Tensor& mode_embed,
                                              torch::Tensor* logits) {
  const int64_t modes = options_.num_modes();
  JP_CHECK(mode_embed.dim() == 3 && mode_embed.size(1) == modes &&
               mode_embed.size(2) == options_.d_embed(),
           "MultiMlpDecoder: mode embeddings must be [M, ", modes, ", ", options_.d_embed(),
           "], got ", mode_embed.sizes());
  const int64_t points = options_.bezier_order() + 1;
  std::vector<torch::Tensor> scores, params;
  for (int64_t k = 0; k < modes; ++k) {
    auto& head = heads_[static_cast<size_t>(k)];
    auto embed = mlp_forward(head.proj, mode_embed.select(1, k));  // [M, D]
    scores.push_back(head.cls->forward(embed));                 // [M, 1]
    params.push_back(head.reg->forward(embed).view({-1, points, 2}));
  }
  auto mode_logits = torch::cat(scores, 1);  // [M, K]
  ModelOutput out;
  out.probs = mode_logits.softmax(1);
  out.control_points = torch::stack(params, 1);  // [M, K, P, 2]
  const auto curves =
      evaluate_bezier(out.control_points, position_, derivative_,
                      static_cast<double>(options_.pred_steps()) * options_.step_dt_s());
  out.trajectories = curves.positions;
  out.velocities = curves.velocities;
  if (logits != nullptr) *logits = mode_logits;
  return out;
}

ModelOutput MultiMlpDecoderImpl::forward(const EncoderOutput& encoded) {
  torch::Tensor logits;
  auto expanded = encoded.actors.unsqueeze(1).expand({-1, options_.num_modes(), -1});
  auto out = decode_modes(expanded, &logits);
  out.num_actors = encoded.num_actors;
  set_pooled_scene_scores(out, logits);
  return out;
}

}  // namespace jp::models
