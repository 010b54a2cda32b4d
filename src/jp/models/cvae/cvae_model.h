// The CVAE of the paper (Section IV-C, Fig. 3; after Casas et al., ILVM): SIMPL's instance
// encoders plus a future-trajectory encoder, a posterior q(B | Y, X, M) and a prior p(B | X, M)
// over per-actor latent tokens b_i in R^{D_B} (diagonal Gaussians), and a deterministic decoder
// that turns one latent sample per actor into one joint scene mode.
//
//   encoder    z_a = proj_actor(ActorNet(X)), z_l = proj_lane(LaneNet(M)), E = proj_rpe(RPE),
//              z_gt = future_net(Y) (an ActorNet over the future in each actor's frame)
//   posterior  [MLP([z_gt ; z_a]) ; z_l] -> n SFT layers -> MLP -> (mu_q, log sigma_q^2)
//   prior      [z_a ; z_l]               -> n SFT layers -> MLP -> (mu_p, log sigma_p^2)
//   decoder    [MLP([z_a ; b]) ; z_l]    -> n SFT layers -> SIMPL's MLP decoder with one mode
//
// Every SFT stack starts from the encoder's RPE embedding E. Training decodes one posterior
// sample (reparameterised); inference decodes K prior samples of every scene as one batch of K
// copies (SftLayer::forward_factorized with a copy dimension), world 1 optionally from the prior
// mean (paper variant b).
#pragma once

#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/pimpl.h>

#include <cstdint>

#include "jp/models/decoders/mlp_decoder.h"
#include "jp/models/motion_model.h"
#include "jp/models/simpl/actor_net.h"
#include "jp/models/simpl/fusion_net.h"
#include "jp/models/simpl/lane_net.h"
#include "jp/models/simpl_options.h"

namespace jp::models {

struct CvaeOptions {
  // Widths, heads, dropout, horizon, Bezier order and the default K (num_modes) of the encoder
  // and decoder; n_scene_layer is not used (see sft_layers).
  TORCH_ARG(SimplOptions, simpl) = SimplOptions();
  TORCH_ARG(int64_t, latent_dim) = 32;     // D_B (paper: 32, ablation 64)
  TORCH_ARG(int64_t, sft_layers) = 2;      // per stack: prior, posterior, decoder (paper: 2 each)
  TORCH_ARG(bool, mean_first) = true;      // inference: world 1 = the prior mean (paper variant b)
  TORCH_ARG(double, min_log_var) = -10.0;  // clamp of the predicted log-variances (stability)
  TORCH_ARG(double, max_log_var) = 6.0;

 public:
  void validate() const;
};

// Channels of the future-trajectory input: x, y, dx, dy (actor frame, m) and the valid flag.
inline constexpr int64_t kFutureChannels = 5;

// One diagonal Gaussian per actor row.
struct LatentGaussian {
  torch::Tensor mean;     // [sum N_a, D_B]
  torch::Tensor log_var;  // [sum N_a, D_B]
};

// KL(q || p) of diagonal Gaussians per row, summed over the latent dims: [sum N_a] (>= 0).
torch::Tensor gaussian_kl(const LatentGaussian& q, const LatentGaussian& p);

// The future-encoder input [sum N_a, 5, T] from pos_fut [sum N_a, T, 2] and has_fut [sum N_a, T]:
// invalid steps are zero; dx, dy are differences to the previous step (the actor frame's origin
// before the first), zero when either end is invalid.
torch::Tensor future_features(const torch::Tensor& pos_fut, const torch::Tensor& has_fut);

// The world probabilities of K prior samples: 1/K + (1e-4 / K) ((K - 1) / 2 - k) for world
// k = 0..K-1 (float32, [K]): strictly decreasing, summing to 1, within 1e-4 of uniform, so that
// no reader that sorts worlds by probability can reorder them differently per actor.
torch::Tensor cvae_world_probabilities(int64_t k);

class CvaeModelImpl : public MotionModelImpl {
 public:
  explicit CvaeModelImpl(const CvaeOptions& options = {});

  // With options.targets: the posterior sample decodes K = 1 and `kl` is set. Without: K prior
  // samples per scene (options.num_samples, default num_modes), uniform probabilities.
  ModelOutput forward(const data::SceneBatch& batch, const ForwardOptions& options) override;
  using MotionModelImpl::forward;

  int64_t num_modes() const override { return options_.simpl().num_modes(); }
  bool generative() const override { return true; }
  // kFused (default): CPU inference runs each copy through the fused in-cache SFT kernels;
  // otherwise (and whenever gradients or a GPU are involved) the factorised ATen maths with a
  // copy dimension.
  void set_fusion_path(FusionPath path) override;

  // The prior of every actor row of `batch` (for tests and analysis).
  LatentGaussian prior(const data::SceneBatch& batch);

  const CvaeOptions& options() const { return options_; }

  ActorNet actor_net{nullptr};
  LaneNet lane_net{nullptr};
  ActorNet future_net{nullptr};
  torch::nn::Sequential proj_actor{nullptr};
  torch::nn::Sequential proj_lane{nullptr};
  torch::nn::Sequential proj_rpe{nullptr};
  torch::nn::Sequential post_proj{nullptr};
  SymmetricFusionTransformer post_sft{nullptr};
  torch::nn::Sequential post_head{nullptr};
  SymmetricFusionTransformer prior_sft{nullptr};
  torch::nn::Sequential prior_head{nullptr};
  torch::nn::Sequential dec_proj{nullptr};
  SymmetricFusionTransformer dec_sft{nullptr};
  MlpDecoder pred_net{nullptr};

 private:
  FusionPath fusion_path_ = FusionPath::kFused;
  struct Encoded {
    torch::Tensor actors;             // [sum N_a, D]
    torch::Tensor lanes;              // [sum N_l, D]
    std::vector<torch::Tensor> edge;  // per scene [1, N, N, D] receiver-major
  };
  Encoded encode(const data::SceneBatch& batch);
  // Runs a stack over per-scene tokens: actor rows [sum N_a, D] (+ lanes) -> [sum N_a, D].
  torch::Tensor run_stack(SymmetricFusionTransformer& stack, const torch::Tensor& actor_tokens,
                          const Encoded& enc, const data::SceneBatch& batch);
  LatentGaussian head_gaussian(torch::nn::Sequential& head, const torch::Tensor& tokens);
  // Decodes latents [C, sum N_a, D_B] into trajectories: returns the [C * sum N_a] decoder output.
  ModelOutput decode(const torch::Tensor& latents, const Encoded& enc,
                     const data::SceneBatch& batch);

  CvaeOptions options_;
};
TORCH_MODULE(CvaeModel);

}  // namespace jp::models
