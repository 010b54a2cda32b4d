// The registry from configuration to model: SIMPL's encoder with one of three decoders (MLP,
// Multi-MLP, Anchor Point Transformer), or the CVAE. All paper models come from here.
#pragma once

#include <cstdint>
#include <memory>

#include "jp/models/cvae/cvae_model.h"
#include "jp/models/model_config.h"
#include "jp/models/motion_model.h"
#include "jp/models/simpl_options.h"

namespace jp::models {

// The model `config` describes, seeded by the current torch seed. Throws jp::ContractError on
// options the model cannot take (ModelConfig::validate() names them as configuration keys).
std::shared_ptr<MotionModelImpl> make_model(const ModelConfig& config);

}  // namespace jp::models
