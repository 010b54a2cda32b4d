// Warm starts (`train --init FILE [--init-partial]`): a new run whose weights come from a
// checkpoint, with a fresh optimizer and schedule.
//
// The weights come from serialize::read_model_weights: a jointpred training checkpoint (its
// model weights), a SIMPL reference .ckpt ({epoch, state_dict, opt_state}) or a plain
// {name: tensor} .pt. Exact mode needs every tensor
// of the model, by name and shape, and nothing else (the error names the first mismatches);
// partial mode (a different architecture, e.g. a joint model or the CVAE's encoders from a
// trained SIMPL) copies every tensor whose name and shape match and reports what it loaded,
// what is new and what it ignored. In partial mode the per-mode heads of a Multi-MLP or Anchor
// Point Transformer decoder (`heads.<k>.cls`, `heads.<k>.reg`, also under `multi_mlp.`) that
// the file lacks start as copies of the shared decoder's `cls` / `reg` of SIMPL when the file has
// them: K copies of a trained head differ only through their fresh `proj` layers, so the modes
// are apart from the first step, where K fresh heads all start near zero and the scene-level
// winner-takes-all loss trains one of them (docs/models.md, "The study's recipe").
#pragma once

#include <torch/nn/module.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "jp/core/status.h"
#include "jp/serialize/checkpoint.h"

namespace jp::train {

struct WarmStartReport {
  int64_t loaded = 0;                 // tensors copied
  int64_t replicated = 0;             // ... of which per-mode heads from a shared decoder tensor
  int64_t model_tensors = 0;          // parameters + buffers of the model
  std::vector<std::string> fresh;     // model tensors the file does not have (kept as initialised)
  std::vector<std::string> ignored;   // file tensors not used: unknown names or other shapes
  std::string summary() const;        // "loaded 200 of 240 tensors, 40 new, 3 ignored (a, b, c)"
};

Expected<WarmStartReport> apply_warm_start(torch::nn::Module& module,
                                           const serialize::StateDict& weights,
                                           bool partial, const std::string& source);

}  // namespace jp::train
