#include "jp/predict/session.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <exception>
#include <new>

#include "jp/data/scene_tensors.h"
#include "jp/models/device.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/motion_model.h"
#include "jp/models/threads.h"
#include "jp/predict/predictor.h"
#include "jp/scene/simpl_scene.h"

namespace jp {

struct Predictor::State {
  PredictorOptions options;
  predict::LoadedModel loaded;
  torch::Device device{torch::kCPU};
  std::mutex forward_mutex;  // one forward pass at a time (shared weights, one generator)
};

namespace {

bool all_finite(const models::ModelOutput& output) {
  for (const torch::Tensor* t : {&output.trajectories, &output.probs, &output.scene_probs}) {
    if (t->defined() && !torch::isfinite(*t).all().item<bool>()) return false;
  }
  return true;
}

// What the preprocessing needs and the in-memory API cannot promise: a focal track, finite
// observed states. (Files read by av2::load_scenario are checked against physical bounds.)
Status check_scenario(const av2::Scenario& scenario) {
  const std::string who = "scenario " + scenario.scenario_id;
  bool focal = false;
  for (const auto& track : scenario.tracks) {
    if (track.track_id == scenario.focal_track_id) focal = true;
    for (const auto& s : track.states) {
      if (!std::isfinite(s.x_W) || !std::isfinite(s.y_W) || !std::isfinite(s.heading_W) ||
          !std::isfinite(s.vx_W) || !std::isfinite(s.vy_W)) {
        return Error(who + ": track " + track.track_id + " has a non-finite state at timestep " +
                     std::to_string(s.timestep));
      }
    }
  }
  if (!focal) return Error(who + ": no focal track ('" + scenario.focal_track_id + "')");
  return {};
}

// The CPU kernels' instruction set for `precision` on `device`.
Expected<models::kernels::KernelIsa> kernel_isa(const std::string& precision,
                                                const torch::Device& device) {
  using models::kernels::KernelIsa;
  if (precision == "fp32") return models::kernels::best_isa();
  if (precision != "bf16") return Error("precision must be fp32 or bf16, got '" + precision + "'");
  if (!device.is_cpu()) {
    return Error("precision bf16 is that of the CPU kernels; on " + device.str() + " use fp32");
  }
  if (!models::kernels::isa_supported(KernelIsa::kAvx512Bf16)) {
    return Error(std::string("precision bf16 needs a CPU with AVX512-BF16; this one runs ") +
                 models::kernels::isa_name(models::kernels::best_isa()) + " (use fp32)");
  }
  return KernelIsa::kAvx512Bf16;
}

}  // namespace

Predictor::Predictor(std::unique_ptr<State> state) : state_(std::move(state)) {}
Predictor::Predictor(Predictor&&) noexcept = default;
Predictor& Predictor::operator=(Predictor&&) noexcept = default;
Predictor::~Predictor() = default;

Expected<Predictor> Predictor::open(const std::filesystem::path& checkpoint,
                                    PredictorOptions options) {
  try {
    if (options.batch_size < 1) return Error("Predictor: batch size must be >= 1");
    JP_RETURN_IF_ERROR(options.scene.validate());
    auto device = models::parse_device(options.device);
    if (!device) return Error("Predictor: " + device.error());
    auto isa = kernel_isa(options.precision, *device);
    if (!isa) return Error("Predictor: " + isa.error());
    models::set_num_threads(models::resolve_threads(options.threads));
    auto state = std::make_unique<State>();
    JP_ASSIGN_OR_RETURN(state->loaded, predict::load_model(checkpoint, options.device, *isa));
    state->device = *device;
    state->options = std::move(options);
    return Predictor(std::move(state));
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    return Error(checkpoint.string() + ": " + e.what());
  }
}

Expected<joint::WorldAssembly> Predictor::resolve(const WorldsOptions& worlds) const {
  const auto& loaded = state_->loaded;
  if (worlds.num_worlds < 1) return Error("number of worlds must be >= 1");
  const auto assembly = worlds.assembly.value_or(loaded.joint ? joint::WorldAssembly::kScene
                                                              : joint::WorldAssembly::kRecombine);
  const int64_t modes = loaded.model->generative() ? worlds.num_worlds : loaded.model->num_modes();
  if (assembly != joint::WorldAssembly::kRecombine && worlds.num_worlds > modes) {
    return Error("--worlds " + std::string(joint::to_string(assembly)) + " gives at most " +
                 std::to_string(modes) + " worlds (the model's modes)");
  }
  return assembly;
}

Expected<Prediction> Predictor::predict(const av2::Scenario& scenario, const av2::StaticMap& map,
                                        const WorldsOptions& worlds) {
  const ScenarioInput input{&scenario, &map};
  return std::move(predict(std::span(&input, 1), worlds).front());
}

std::vector<Expected<Prediction>> Predictor::predict(std::span<const ScenarioInput> inputs,
                                                     const WorldsOptions& worlds,
                                                     PredictTimings* timings) {
  using Clock = std::chrono::steady_clock;
  const auto seconds = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  PredictTimings local;
  auto t0 = Clock::now();
  std::vector<Expected<Prediction>> out(inputs.size(), Expected<Prediction>(Error{"not run"}));
  try {
    auto assembly = resolve(worlds);
    if (!assembly) {
      for (auto& o : out) o = Error{assembly.error()};
      return out;
    }
    // Preprocessing, outside the lock.
    std::vector<data::SceneTensors> scenes;
    std::vector<size_t> slot;  // input index of each scene
    for (size_t i = 0; i < inputs.size(); ++i) {
      const auto& in = inputs[i];
      if (in.scenario == nullptr || in.map == nullptr) {
        out[i] = Error{"Predictor: input " + std::to_string(i) + " lacks its scenario or map"};
        continue;
      }
      if (Status ok = check_scenario(*in.scenario); !ok) {
        out[i] = Error{ok.message()};
        continue;
      }
      auto built = scene::build_simpl_scene(*in.scenario, *in.map, state_->options.scene);
      if (!built) {
        out[i] = Error{"scenario " + in.scenario->scenario_id + ": " + built.error()};
        continue;
      }
      scenes.push_back(data::to_scene_tensors(*built));
      slot.push_back(i);
    }
    local.preprocess += seconds(t0);
    if (scenes.empty()) {
      if (timings != nullptr) timings->preprocess += local.preprocess;
      return out;
    }
    std::vector<models::ModelOutput> outputs;
    t0 = Clock::now();
    {
      std::lock_guard<std::mutex> lock(state_->forward_mutex);
      models::ForwardOptions forward;
      forward.num_samples = state_->loaded.model->generative() ? worlds.num_worlds : 0;
      forward.mean_first = worlds.mean_first;
      if (worlds.seed) torch::manual_seed(*worlds.seed);
      outputs = predict::run_model(*state_->loaded.model, scenes, state_->options.batch_size,
                                   state_->device, forward);
    }
    local.forward += seconds(t0);
    t0 = Clock::now();
    for (size_t b = 0; b < scenes.size(); ++b) {
      const auto& scenario = *inputs[slot[b]].scenario;
      if (!all_finite(outputs[b])) {
        out[slot[b]] = Error{"scenario " + scenario.scenario_id +
                             ": the model's outputs for this scene are not finite"};
        continue;
      }
      auto marginal = predict::to_marginal_forecast(scenario, scenes[b], outputs[b]);
      if (!worlds.with_gt) marginal.gt.reset();
      out[slot[b]] = joint::assemble_worlds(marginal, *assembly, worlds.num_worlds);
    }
    local.assemble += seconds(t0);
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    for (auto& o : out) {
      if (!o) o = Error{std::string("Predictor: ") + e.what()};
    }
  }
  if (timings != nullptr) {
    timings->preprocess += local.preprocess;
    timings->forward += local.forward;
    timings->assemble += local.assemble;
  }
  return out;
}

const std::string& Predictor::description() const { return state_->loaded.description; }
bool Predictor::joint() const { return state_->loaded.joint; }
bool Predictor::generative() const { return state_->loaded.model->generative(); }
const PredictorOptions& Predictor::options() const { return state_->options; }
models::MotionModelImpl& Predictor::model() { return *state_->loaded.model; }

}  // namespace jp
