// SIMPL's MLPDecoder with the Bezier head (simpl-spec.md §2.7).
#pragma once

#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

#include "jp/models/decoders/trajectory_decoder.h"

namespace jp::models {

struct MlpDecoderOptions {
  TORCH_ARG(int64_t, d_embed) = 128;
  TORCH_ARG(int64_t, num_modes) = 6;
  TORCH_ARG(int64_t, pred_steps) = 60;
  TORCH_ARG(int64_t, bezier_order) = 7;
  TORCH_ARG(double, step_dt_s) = 0.1;
};

// multihead_proj: Linear(D, KD/2) LN ReLU Linear(KD/2, KD) LN(KD) ReLU, viewed mode-major
// [K, M, D]; cls: (Linear LN ReLU) x 2, Linear(D, 1), softmax over modes; reg: same MLP ending in
// Linear(D, 2(order + 1)) = control points; traj = T P, vel = Tp diff(P) / (T_steps dt).
class MlpDecoderImpl : public TrajectoryDecoderImpl {
 public:
  explicit MlpDecoderImpl(const MlpDecoderOptions& options);

  ModelOutput forward(const EncoderOutput& encoded) override;
  // actor_embed [M, D] -> outputs for the M rows (num_actors and scene scores left empty);
  // `logits`, when given, receives the mode scores before the softmax [M, K].
  ModelOutput decode(const torch::Tensor& actor_embed, torch::Tensor* logits = nullptr);

  // Bezier matrices cast to `like`'s dtype and device (cached; not part of the state dict, so a
  // later .to() cannot leave them behind, unlike the reference's attributes, §8B.7).
  const torch::Tensor& position_basis(const torch::Tensor& like);    // [T, P]
  const torch::Tensor& derivative_basis(const torch::Tensor& like);  // [T, P - 1]

  torch::nn::Sequential multihead_proj{nullptr};
  torch::nn::Sequential cls{nullptr};
  torch::nn::Sequential reg{nullptr};

  const MlpDecoderOptions& options() const { return options_; }

 private:
  const torch::Tensor& cached(const torch::Tensor& master, torch::Tensor& cache,
                              const torch::Tensor& like);

  MlpDecoderOptions options_;
  torch::Tensor position_f64_;    // [T, P] f64 CPU
  torch::Tensor derivative_f64_;  // [T, P - 1] f64 CPU
  torch::Tensor position_cache_;
  torch::Tensor derivative_cache_;
};
TORCH_MODULE(MlpDecoder);

}  // namespace jp::models
