// The SIMPL model (simpl-spec.md §2): ActorNet, LaneNet, FusionNet and a trajectory decoder
// (`pred_net`, the MLP/Bezier decoder by default). Parameter names and order equal the reference
// state dict (§3), so reference checkpoints load by name.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>

#include <memory>

#include "jp/data/scene_batch.h"
#include "jp/models/decoders/trajectory_decoder.h"
#include "jp/models/encoder_output.h"
#include "jp/models/model_output.h"
#include "jp/models/motion_model.h"
#include "jp/models/simpl/actor_net.h"
#include "jp/models/simpl/fusion_net.h"
#include "jp/models/simpl/lane_net.h"
#include "jp/models/simpl_options.h"

namespace jp::models {

// Contract checks of a batch against the input widths of `options` (scene counts, tensor shapes,
// row sums); `who` names the model in the message. Shared by every model on SIMPL's encoders.
void check_scene_batch(const data::SceneBatch& batch, const SimplOptions& options, const char* who);

class SimplModelImpl : public MotionModelImpl {
 public:
  // SIMPL with the MLP (Bezier) decoder.
  explicit SimplModelImpl(const SimplOptions& options = {});
  // The SIMPL encoder with another decoder (registered as `pred_net`).
  SimplModelImpl(const SimplOptions& options, std::shared_ptr<TrajectoryDecoderImpl> decoder);

  // Encoder only; lane tokens are computed when need_lanes (or the decoder asks for them).
  EncoderOutput encode(const data::SceneBatch& batch, bool need_lanes = false);
  // Encoder + decoder; outputs concatenated over the scenes (ModelOutput::scene narrows).
  // `options` is ignored (SIMPL and its decoders are deterministic).
  ModelOutput forward(const data::SceneBatch& batch, const ForwardOptions& options) override;
  using MotionModelImpl::forward;

  int64_t num_modes() const override { return options_.num_modes(); }
  void set_fusion_path(FusionPath path) override;
  FusionPath fusion_path() const { return fusion_net->path(); }
  const SimplOptions& options() const { return options_; }

  ActorNet actor_net{nullptr};
  LaneNet lane_net{nullptr};
  FusionNet fusion_net{nullptr};
  std::shared_ptr<TrajectoryDecoderImpl> pred_net;

 private:
  SimplOptions options_;
};
TORCH_MODULE(SimplModel);

}  // namespace jp::models
