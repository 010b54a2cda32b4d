// jp::Predictor: joint prediction as a library call. It loads a model once (any model of the
// paper: SIMPL with recombination or naive worlds, the scene-level models, the CVAE), resolves the
// device and the thread count once, and predicts AV2 scenarios held in memory: the scored
// actors' K worlds in the city frame, with probabilities and track ids.
//
//   auto predictor = jp::Predictor::open("run/best.ckpt", {.device = "cpu", .threads = 1});
//   if (!predictor) { /* predictor.error(): one line naming the file and the cause */ }
//   auto worlds = predictor->predict(scenario, map);   // Expected<jp::Prediction>
//
// Errors are values, never exceptions or exits: a checkpoint of an unknown format or a
// mismatched architecture (at open), a scenario without a focal track, non-finite positions, a
// scene the model gives non-finite outputs for (at predict). Nothing escapes the API but
// std::bad_alloc.
//
// Thread safety: one Predictor may be shared by several threads, and predict() may be called
// concurrently. The preprocessing and the world assembly of concurrent calls run in parallel;
// their forward passes are serialised by the Predictor's own mutex (they share the model's
// weights, and the generative models draw their latent samples from one generator: a call with
// a seed gets the same worlds whatever other threads do). Tested:
// tests/predict/session_test.cpp.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "jp/av2/scenario.h"
#include "jp/av2/static_map.h"
#include "jp/core/status.h"
#include "jp/eval/forecast.h"
#include "jp/joint/recombination.h"
#include "jp/scene/scene_options.h"

namespace jp {

namespace models {
class MotionModelImpl;
}

struct PredictorOptions {
  std::string device = "cpu";  // cpu | cuda | cuda:N
  int threads = 1;             // torch + OpenBLAS threads, set at open(); 0: every core
  int64_t batch_size = 16;     // scenes per forward pass of a batched call
  scene::SceneOptions scene;   // preprocessing (the reference's by default)
  // fp32 | bf16. bf16: the CPU kernels' GEMMs take their inputs rounded to bfloat16 and sum in
  // fp32 (models::kernels::KernelIsa::kAvx512Bf16; CPUs with AVX512-BF16 only, else open()
  // fails), twice the GEMM throughput; outputs move by bfloat16's rounding (docs/library.md).
  std::string precision = "fp32";
};

struct WorldsOptions {
  // nullopt: what the model was trained for (recombination for a marginal model, the scene
  // modes for a joint one, K prior samples for a CVAE).
  std::optional<joint::WorldAssembly> assembly;
  int num_worlds = 6;  // K
  // Generative models: the latent samples' seed, set before this call's forward passes.
  // nullopt continues the stream of the previous call (predict_dataset seeds its first batch
  // only: a data set's worlds are those of one seeded stream).
  std::optional<uint64_t> seed = 0;
  std::optional<bool> mean_first;  // generative: world 1 = the prior mean (unset: the model's)
  bool with_gt = true;             // attach the ground truth when the scenario has a future
};

// The scored actors' worlds of one scenario: scenario_id, track_ids (focal first), probs [K],
// pred_W [K, A, 60, 2] in the city frame (eval/forecast.h), gt when the scenario has a future.
using Prediction = eval::Forecast;

// Where a call's time went (seconds), added to by predict() when given.
struct PredictTimings {
  double preprocess = 0;  // SIMPL scenes from the scenarios
  double forward = 0;     // the model, waiting for the lock included
  double assemble = 0;    // back to the city frame, worlds
};

struct ScenarioInput {
  const av2::Scenario* scenario = nullptr;
  const av2::StaticMap* map = nullptr;
};

class Predictor {
 public:
  static Expected<Predictor> open(const std::filesystem::path& checkpoint,
                                  PredictorOptions options = {});
  Predictor(Predictor&&) noexcept;
  Predictor& operator=(Predictor&&) noexcept;
  ~Predictor();

  Expected<Prediction> predict(const av2::Scenario& scenario, const av2::StaticMap& map,
                               const WorldsOptions& worlds = {});
  // Several scenarios, batch_size scenes per forward pass; one result per input, in order.
  std::vector<Expected<Prediction>> predict(std::span<const ScenarioInput> inputs,
                                            const WorldsOptions& worlds = {},
                                            PredictTimings* timings = nullptr);

  // The assembly `worlds` resolves to for this model, or why it cannot give them.
  Expected<joint::WorldAssembly> resolve(const WorldsOptions& worlds) const;
  const std::string& description() const;  // e.g. "jointpred checkpoint (epoch 12, ...)"
  bool joint() const;                      // trained for joint worlds
  bool generative() const;
  const PredictorOptions& options() const;
  // The loaded model (eval mode, on the device), e.g. for timing its forward pass alone.
  models::MotionModelImpl& model();

 private:
  struct State;
  explicit Predictor(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace jp
