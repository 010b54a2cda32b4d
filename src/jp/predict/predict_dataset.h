// Predicting a whole AV2 data set: scenario files -> SIMPL scenes -> batched forward passes ->
// marginal forecasts in the city frame -> joint worlds (recombination or naive). Broken
// scenarios are skipped with the reason. Used by `jointpred predict`, `eval --checkpoint` and
// `demo`.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "jp/core/status.h"
#include "jp/eval/forecast.h"
#include "jp/joint/recombination.h"
#include "jp/predict/session.h"
#include "jp/scene/scene_options.h"

namespace jp::predict {

struct PredictOptions {
  std::filesystem::path checkpoint;  // ours, SIMPL reference, or plain state dict
  std::filesystem::path data;        // AV2 tree, split folder, scenario folder or file
  std::string device = "cpu";        // cpu | cuda | cuda:N
  int threads = 1;                   // torch + OpenBLAS threads; 0: all cores (models/threads.h)
  std::string precision = "fp32";    // fp32 | bf16 (PredictorOptions::precision)
  int64_t batch_size = 16;           // scenes per forward pass
  // nullopt: what the model was trained for (recombine for marginal models, scene for joint).
  std::optional<joint::WorldAssembly> worlds;
  int num_worlds = 6;                // K (generative models draw this many samples)
  uint64_t seed = 0;                 // latent sampling of generative models (reproducible)
  std::optional<bool> mean_first;    // generative: world 1 = prior mean (unset: the model's)
  bool with_gt = true;               // attach ground truth when the scenario has a future
  bool require_future = false;       // skip (and count) scenarios without a future (test split)
  int64_t max_scenarios = 0;         // first N scenarios only; 0: all
  scene::SceneOptions scene;         // preprocessing
  bool show_progress = true;
};

struct PredictResult {
  std::vector<eval::Forecast> forecasts;  // discovery order
  struct Skip {
    std::string what;
    std::string reason;
  };
  std::vector<Skip> skipped;        // broken scenarios and scenes the model could not predict
  int64_t without_future = 0;       // require_future: scenarios left out (no ground truth)
  std::string model_description;
  joint::WorldAssembly worlds = joint::WorldAssembly::kRecombine;  // the assembly used
  double load_seconds = 0;      // files + preprocessing
  double forward_seconds = 0;   // model
  double assemble_seconds = 0;  // back-transform + world assembly
};

// Opens the checkpoint (jp::Predictor) and predicts the data set.
Expected<PredictResult> predict_dataset(const PredictOptions& options);
// The same with a model already open: checkpoint, device, threads, batch_size and scene of
// `options` are the Predictor's, not read here. Callers that predict several times (seeds,
// variants, splits) open the model once.
Expected<PredictResult> predict_dataset(Predictor& predictor, const PredictOptions& options);

// The --worlds choice: "auto" (nullopt: what the model was trained for) or a WorldAssembly name.
Expected<std::optional<joint::WorldAssembly>> parse_worlds_choice(const std::string& text);

}  // namespace jp::predict
