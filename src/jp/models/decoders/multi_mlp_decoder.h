// The Multi-MLP decoder (paper Section IV-B, model (3)): one decoder MLP per scene mode with its
// own weights, so that the winner-takes-all scene loss trains each mode's head alone instead of
// averaging one head's weights over all modes (Janjoš et al.). Each head is SIMPL's decoder for a
// single mode: a projection, a score MLP and a Bezier control-point MLP.
#pragma once

#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <vector>

#include "jp/models/decoders/trajectory_decoder.h"

namespace jp::models {

struct MultiMlpDecoderOptions {
  TORCH_ARG(int64_t, d_embed) = 128;
  TORCH_ARG(int64_t, num_modes) = 6;
  TORCH_ARG(int64_t, pred_steps) = 60;
  TORCH_ARG(int64_t, bezier_order) = 7;
  TORCH_ARG(double, step_dt_s) = 0.1;
};

// heads.k = {proj: Linear LN ReLU (D -> D); cls: (Linear LN ReLU) x 2, Linear(D, 1);
//            reg: (Linear LN ReLU) x 2, Linear(D, 2(order + 1))}.
class MultiMlpDecoderImpl : public TrajectoryDecoderImpl {
 public:
  explicit MultiMlpDecoderImpl(const MultiMlpDecoderOptions& options);

  // Every head reads the same fused actor token.
  ModelOutput forward(const EncoderOutput& encoded) override;
  // Head k reads mode_embed[:, k] ([M, K, D], e.g. the refined anchors); num_actors and the
  // scene scores are left to the caller. `logits` receives the mode scores [M, K].
  ModelOutput decode_modes(const torch::Tensor& mode_embed, torch::Tensor* logits);

  const MultiMlpDecoderOptions& options() const { return options_; }

  torch::nn::ModuleList heads{nullptr};

 private:
  struct Head {
    torch::nn::Sequential proj, cls, reg;
  };
  MultiMlpDecoderOptions options_;
  std::vector<Head> heads_;
  torch::Tensor position_;    // [T, P] f32 buffer
  torch::Tensor derivative_;  // [T, P - 1] f32 buffer
};
TORCH_MODULE(MultiMlpDecoder);

// Bezier control points [M, K, P, 2] -> positions and velocities [M, K, T, 2] (SIMPL's head).
struct BezierTrajectories {
  torch::Tensor positions;
  torch::Tensor velocities;
};
BezierTrajectories evaluate_bezier(const torch::Tensor& control_points,
                                   const torch::Tensor& position_basis,
                                   const torch::Tensor& derivative_basis, double horizon_s);

}  // namespace jp::models
