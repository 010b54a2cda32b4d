#include "jp/predict/predictor.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "jp/core/check.h"
#include "jp/core/log.h"
#include "jp/data/collate.h"
#include "jp/models/device.h"
#include "jp/models/model_config.h"
#include "jp/models/model_factory.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/serialize/checkpoint.h"

namespace jp::predict {

Expected<LoadedModel> load_model(const std::filesystem::path& checkpoint,
                                 const std::string& device_text, models::kernels::KernelIsa isa) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(checkpoint, ec)) {
    return Error(checkpoint.string() + ": no such checkpoint file");
  }
  auto parsed = models::parse_device(device_text);
  if (!parsed) return Error("--device: " + parsed.error());
  const torch::Device device = *parsed;
  LoadedModel loaded;
  auto ours = serialize::load_checkpoint(checkpoint);
  if (ours) {
    auto config = models::read_trained_model_config(ours->config_text, checkpoint.string());
    if (!config) return Error(config.error());
    try {
      loaded.model = models::make_model(config->model);
    } catch (const ContractError& e) {
      return Error(checkpoint.string() + ": bad model configuration: " + e.what());
    }
    JP_RETURN_IF_ERROR(serialize::load_state_dict(*loaded.model, ours->model, checkpoint.string()));
    loaded.joint = config->joint();
    loaded.description = "jointpred checkpoint (epoch " + std::to_string(ours->epoch) + ", " +
                         config->model.architecture() + ", loss " +
                         models::to_string(config->loss_kind) + ")";
  } else {
    auto state = serialize::read_state_dict_file(checkpoint);
    if (!state) {
      return Error(checkpoint.string() + ": neither a jointpred checkpoint (" + ours.error() +
                   ") nor a SIMPL state dict (" + state.error() + ")");
    }
    loaded.model = std::make_shared<models::SimplModelImpl>(models::SimplOptions{});
    JP_RETURN_IF_ERROR(serialize::load_state_dict(*loaded.model, *state, checkpoint.string()));
    loaded.description = "SIMPL state dict";
  }
  loaded.model->to(device);
  loaded.model->prepare_inference(isa);  // eval mode, weights packed once for the CPU kernels
  return loaded;
}

void actor_to_city(const float* traj_A, int64_t num_points, double ctr_x, double ctr_y,
                   double vec_x, double vec_y, const double orig[2], const double rot[4],
                   double* out_W) {
  const double theta = std::atan2(vec_y, vec_x);
  const double c = std::cos(theta), s = std::sin(theta);
  for (int64_t p = 0; p < num_points; ++p) {
    const double x = traj_A[2 * p], y = traj_A[2 * p + 1];
    // p_S = p_A R^T + ctr with R = [[c, -s], [s, c]].
    const double sx = c * x - s * y + ctr_x;
    const double sy = s * x + c * y + ctr_y;
    // p_W = p_S ROT^T + ORIG.
    out_W[2 * p] = rot[0] * sx + rot[1] * sy + orig[0];
    out_W[2 * p + 1] = rot[2] * sx + rot[3] * sy + orig[1];
  }
}

std::optional<eval::GroundTruth> scored_ground_truth(const av2::Scenario& scenario) {
  if (!scenario.has_future()) return std::nullopt;
  const auto scored = scenario.scored_tracks();
  eval::GroundTruth gt;
  const int steps = av2::kNumFutureSteps;
  gt.positions_W.assign(scored.size() * steps * 2, 0.0);
  gt.valid.assign(scored.size() * steps, 0);
  for (size_t a = 0; a < scored.size(); ++a) {
    for (int t = 0; t < steps; ++t) {
      if (const auto* state = scored[a]->state_at(av2::kNumObservedSteps + t)) {
        gt.positions_W[(a * steps + t) * 2] = state->x_W;
        gt.positions_W[(a * steps + t) * 2 + 1] = state->y_W;
        gt.valid[a * steps + t] = 1;
      }
    }
  }
  return gt;
}

joint::MarginalForecast to_marginal_forecast(const av2::Scenario& scenario,
                                             const data::SceneTensors& scene,
                                             const models::ModelOutput& output) {
  const auto scored = scenario.scored_tracks();
  const auto probs = output.probs.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  const auto traj = output.trajectories.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  const int64_t modes = traj.size(1), steps = traj.size(2);
  const auto orig_t = scene.orig.to(torch::kFloat64).contiguous();
  const auto rot_t = scene.rot.to(torch::kFloat64).contiguous();
  const auto ctrs = scene.actor_ctrs.to(torch::kFloat64).contiguous();
  const auto vecs = scene.actor_vecs.to(torch::kFloat64).contiguous();
  const double orig[2] = {orig_t.data_ptr<double>()[0], orig_t.data_ptr<double>()[1]};
  const double* rot = rot_t.data_ptr<double>();
  const double* ctr = ctrs.data_ptr<double>();
  const double* vec = vecs.data_ptr<double>();
  const double* prob = probs.data_ptr<double>();
  const float* traj_data = traj.data_ptr<float>();

  std::unordered_map<std::string, int64_t> actor_of;
  for (int64_t i = 0; i < scene.num_actors(); ++i)
    actor_of[scene.track_ids[static_cast<size_t>(i)]] = i;

  joint::MarginalForecast marginal;
  marginal.scenario_id = scenario.scenario_id;
  marginal.num_modes = static_cast<int>(modes);
  marginal.num_steps = static_cast<int>(steps);
  for (const auto* track : scored) marginal.track_ids.push_back(track->track_id);
  const int64_t num_scored = static_cast<int64_t>(scored.size());
  marginal.probs.assign(static_cast<size_t>(num_scored * modes), 0.0);
  marginal.traj_W.assign(static_cast<size_t>(num_scored * modes * steps * 2), 0.0);
  for (int64_t a = 0; a < num_scored; ++a) {
    double* out = marginal.traj_W.data() + a * modes * steps * 2;
    const auto found = actor_of.find(scored[static_cast<size_t>(a)]->track_id);
    if (found == actor_of.end()) {
      // Not a model actor: constant velocity from the last observed state, equal probabilities.
      log::warn("{}: scored track {} is not a model actor; constant-velocity forecast",
                scenario.scenario_id, scored[static_cast<size_t>(a)]->track_id);
      std::vector<double> cv(static_cast<size_t>(steps * 2), 0.0);
      if (steps == av2::kNumFutureSteps)
        constant_velocity_track(*scored[static_cast<size_t>(a)], cv.data());
      for (int64_t k = 0; k < modes; ++k) {
        marginal.probs[static_cast<size_t>(a * modes + k)] = 1.0 / static_cast<double>(modes);
        std::copy(cv.begin(), cv.end(), out + k * steps * 2);
      }
      continue;
    }
    const int64_t row = found->second;
    for (int64_t k = 0; k < modes; ++k) {
      marginal.probs[static_cast<size_t>(a * modes + k)] = prob[row * modes + k];
    }
    actor_to_city(traj_data + row * modes * steps * 2, modes * steps, ctr[2 * row],
                  ctr[2 * row + 1], vec[2 * row], vec[2 * row + 1], orig, rot, out);
  }
  if (output.scene_probs.defined()) {
    const auto sp = output.scene_probs.detach().to(torch::kCPU, torch::kFloat64).contiguous();
    marginal.scene_probs.assign(sp.data_ptr<double>(), sp.data_ptr<double>() + modes);
  }
  if (steps == av2::kNumFutureSteps) marginal.gt = scored_ground_truth(scenario);
  return marginal;
}

bool constant_velocity_track(const av2::Track& track, double* out_W) {
  const av2::ObjectState* last = nullptr;
  for (const auto& state : track.states) {
    if (state.timestep <= av2::kCurrentStep) last = &state;
  }
  for (int t = 0; t < av2::kNumFutureSteps; ++t) {
    const double dt = last ? (av2::kNumObservedSteps + t - last->timestep) / av2::kStepHz : 0.0;
    out_W[2 * t] = last ? last->x_W + last->vx_W * dt : 0.0;
    out_W[2 * t + 1] = last ? last->y_W + last->vy_W * dt : 0.0;
  }
  return last != nullptr;
}

eval::Forecast constant_velocity_forecast(const av2::Scenario& scenario) {
  std::vector<std::string> ids;
  for (const auto* track : scenario.scored_tracks()) ids.push_back(track->track_id);
  auto forecast = eval::make_forecast(scenario.scenario_id, ids, 1);
  const auto scored = scenario.scored_tracks();
  for (size_t a = 0; a < scored.size(); ++a) {
    constant_velocity_track(*scored[a], forecast.trajectory(0, static_cast<int>(a)).data());
  }
  forecast.probs = {1.0};
  forecast.gt = scored_ground_truth(scenario);
  return forecast;
}

std::vector<models::ModelOutput> run_model(models::MotionModelImpl& model,
                                           std::span<const data::SceneTensors> scenes,
                                           int64_t batch_size, const torch::Device& device,
                                           const models::ForwardOptions& forward) {
  std::vector<models::ModelOutput> out;
  out.reserve(scenes.size());
  c10::InferenceMode inference;
  for (size_t begin = 0; begin < scenes.size(); begin += static_cast<size_t>(batch_size)) {
    const size_t count = std::min(scenes.size() - begin, static_cast<size_t>(batch_size));
    auto batch = data::collate_inputs(scenes.subspan(begin, count));
    if (device != torch::Device(torch::kCPU)) batch = batch.to(device);
    const auto output = model.forward(batch, forward);
    for (size_t b = 0; b < count; ++b) {
      auto one = output.scene(static_cast<int64_t>(b));
      // Own the rows on the CPU (the batch tensors are released with the next batch).
      one.probs = one.probs.to(torch::kCPU).clone();
      one.trajectories = one.trajectories.to(torch::kCPU).clone();
      if (one.velocities.defined()) one.velocities = one.velocities.to(torch::kCPU).clone();
      if (one.control_points.defined())
        one.control_points = one.control_points.to(torch::kCPU).clone();
      if (one.scene_logits.defined()) one.scene_logits = one.scene_logits.to(torch::kCPU).clone();
      if (one.scene_probs.defined()) one.scene_probs = one.scene_probs.to(torch::kCPU).clone();
      out.push_back(std::move(one));
    }
  }
  return out;
}

}  // namespace jp::predict
