// The interface every prediction model of jointpred implements (SIMPL with any of its decoders,
// the CVAE), so that the trainer, the predictor and the benchmarks handle all paper models alike.
#pragma once

#include <torch/nn/module.h>

#include <cstdint>
#include <memory>
#include <optional>

#include "jp/data/scene_batch.h"
#include "jp/data/scene_targets.h"
#include "jp/models/layers/packed_linear.h"
#include "jp/models/model_output.h"
#include "jp/models/simpl_options.h"

namespace jp::models {

struct ForwardOptions {
  // The ground-truth future of the batch's actors. Generative models then infer the latents
  // from the posterior (training, validation loss); deterministic models ignore it.
  const data::SceneTargets* targets = nullptr;
  // Generative models without targets: latent samples per scene, K (0: the model's num_modes).
  int64_t num_samples = 0;
  // Generative models: whether world 1 decodes the prior mean (unset: the model's option).
  std::optional<bool> mean_first;
};

class MotionModelImpl : public torch::nn::Module {
 public:
  ~MotionModelImpl() override = default;

  // Outputs concatenated over the scenes (ModelOutput::scene narrows). K = num_modes(), or for
  // a generative model without targets the number of samples (1 with targets).
  virtual ModelOutput forward(const data::SceneBatch& batch, const ForwardOptions& options) = 0;
  ModelOutput forward(const data::SceneBatch& batch) { return forward(batch, ForwardOptions{}); }

  // Modes (deterministic) or default samples (generative) per actor.
  virtual int64_t num_modes() const = 0;
  // True for models whose K outputs are samples of a latent (any K at inference).
  virtual bool generative() const { return false; }
  // How the SFT layers are evaluated (no effect on the maths).
  virtual void set_fusion_path(FusionPath path) = 0;
  // Eval mode, with the weights packed for the fused CPU inference kernels of `isa`
  // (layers/packed_linear.h). Without it a forward runs the ATen maths. train() drops the packs;
  // prepare again after changing the weights.
  void prepare_inference(kernels::KernelIsa isa = kernels::best_isa()) {
    models::prepare_inference(*this, isa);
  }
};

}  // namespace jp::models
