// Inference: a trained model (our checkpoint, a SIMPL reference checkpoint or a plain state-dict
// .pt) applied to AV2 scenarios, giving each scenario's marginal forecasts of the scored actors
// in the city frame (simpl-spec.md §6 back-transform, in float64) with the ground truth
// from the scenario file itself (float64, exact), ready for joint::assemble_worlds, the metrics
// and the submission writers.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "jp/av2/scenario.h"
#include "jp/core/status.h"
#include "jp/data/scene_tensors.h"
#include "jp/joint/recombination.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/model_output.h"
#include "jp/models/motion_model.h"

namespace jp::predict {

struct LoadedModel {
  std::shared_ptr<models::MotionModelImpl> model;
  std::string description;  // "jointpred checkpoint (epoch 12, anchor / scene)" / "SIMPL state dict"
  bool joint = false;       // trained for joint worlds (scene loss, ELBO): worlds = its modes
};

// Detects the format: our training checkpoint (its stored configuration gives the architecture
// and the loss) or a reference / plain state dict (the default SIMPL AV2 architecture, marginal).
// Eval mode, on `device`, the weights packed for the CPU kernels of `isa` (models::kernels).
Expected<LoadedModel> load_model(const std::filesystem::path& checkpoint,
                                 const std::string& device = "cpu",
                                 models::kernels::KernelIsa isa = models::kernels::best_isa());

// The marginal forecast of one scene: every scored track of `scenario` (categories 2 and 3,
// focal first), modes and probabilities from `output` (that scene's rows), and the scene
// probabilities when the output has them. A scored track that
// is not a model actor (dropped by the preprocessing, e.g. far from the map) gets a
// constant-velocity extrapolation in every mode, with a warning. Ground truth is attached when
// the scenario has future rows.
joint::MarginalForecast to_marginal_forecast(const av2::Scenario& scenario,
                                             const data::SceneTensors& scene,
                                             const models::ModelOutput& output);

// Positions of actor-frame trajectories in the city frame: p_S = p_A R_a^T + ctr_a,
// p_W = p_S ROT^T + ORIG, in float64. traj_A is [K, T, 2] of one actor.
void actor_to_city(const float* traj_A, int64_t num_points, double ctr_x, double ctr_y,
                   double vec_x, double vec_y, const double orig[2], const double rot[4],
                   double* out_W);

// The ground truth of the scenario's scored tracks at timesteps 50..109 (city frame), or nullopt
// for the test split.
std::optional<eval::GroundTruth> scored_ground_truth(const av2::Scenario& scenario);

// Constant-velocity extrapolation of one track from its last observed state (timestep <= 49)
// over the 60 future steps, city frame: out_W is [60, 2]. A track without an observed state
// gets zeros and `false`.
bool constant_velocity_track(const av2::Track& track, double* out_W);

// The constant-velocity baseline of a scenario: one world (probability 1) holding every scored
// track's extrapolation, with the ground truth when the scenario has a future.
eval::Forecast constant_velocity_forecast(const av2::Scenario& scenario);

// Runs the model over scenes in batches (inference mode) and returns each scene's output.
// `forward` sets the number of latent samples of generative models.
std::vector<models::ModelOutput> run_model(models::MotionModelImpl& model,
                                           std::span<const data::SceneTensors> scenes,
                                           int64_t batch_size, const torch::Device& device,
                                           const models::ForwardOptions& forward = {});

}  // namespace jp::predict
