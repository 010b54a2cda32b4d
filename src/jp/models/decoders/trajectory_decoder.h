// Interface of the heads that turn encoder tokens into K trajectories per actor (the MLP decoder
// here; Multi-MLP, Anchor Point Transformer and the CVAE decoder later). Registered in the model
// as `pred_net`, so each implementation names its children like the reference's decoder.
#pragma once

#include <torch/nn/module.h>

#include "jp/models/encoder_output.h"
#include "jp/models/model_output.h"

namespace jp::models {

class TrajectoryDecoderImpl : public torch::nn::Module {
 public:
  ~TrajectoryDecoderImpl() override = default;

  // Returns outputs for every actor row of `encoded` (num_actors copied through).
  virtual ModelOutput forward(const EncoderOutput& encoded) = 0;
  // Whether forward reads encoded.lanes (the encoder skips that work otherwise).
  virtual bool needs_lane_tokens() const { return false; }
};

}  // namespace jp::models
