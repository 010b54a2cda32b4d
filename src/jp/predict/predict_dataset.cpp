#include "jp/predict/predict_dataset.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "jp/av2/dataset.h"
#include "jp/core/log.h"
#include "jp/core/progress.h"
#include "jp/data/scene_tensors.h"
#include "jp/models/device.h"
#include "jp/models/threads.h"
#include "jp/predict/predictor.h"
#include "jp/scene/simpl_scene.h"

namespace jp::predict {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

bool all_finite(const models::ModelOutput& output) {
  for (const torch::Tensor* t : {&output.trajectories, &output.probs, &output.scene_probs}) {
    if (t->defined() && !torch::isfinite(*t).all().item<bool>()) return false;
  }
  return true;
}

}  // namespace

Expected<std::optional<joint::WorldAssembly>> parse_worlds_choice(const std::string& text) {
  if (text == "auto") return std::optional<joint::WorldAssembly>();
  const auto assembly = joint::parse_world_assembly(text);
  if (!assembly) {
    return Error("--worlds: '" + text + "' is not one of: auto, recombine, naive, scene");
  }
  return std::optional<joint::WorldAssembly>(*assembly);
}

Expected<PredictResult> predict_dataset(const PredictOptions& options) {
  if (options.batch_size < 1) return Error("predict: batch size must be >= 1");
  if (options.num_worlds < 1) return Error("predict: number of worlds must be >= 1");
  JP_RETURN_IF_ERROR(options.scene.validate());
  models::set_num_threads(models::resolve_threads(options.threads));
  JP_ASSIGN_OR_RETURN(auto loaded, load_model(options.checkpoint, options.device));
  const auto assembly = options.worlds.value_or(loaded.joint ? joint::WorldAssembly::kScene
                                                                 : joint::WorldAssembly::kRecombine);
  const bool generative = loaded.model->generative();
  const int64_t modes = generative ? options.num_worlds : loaded.model->num_modes();
  if (assembly != joint::WorldAssembly::kRecombine && options.num_worlds > modes) {
    return Error("predict: --worlds " + std::string(joint::to_string(assembly)) + " gives at most " +
                 std::to_string(modes) + " worlds (the model's modes)");
  }
  if (assembly == joint::WorldAssembly::kScene && !loaded.joint) {
    log::warn("predict: {} was trained with the marginal loss; its scene probabilities (pooled "
              "mode scores) were never trained", options.checkpoint.string());
  }
  models::ForwardOptions forward;
  forward.num_samples = generative ? options.num_worlds : 0;
  forward.mean_first = options.mean_first;
  torch::manual_seed(options.seed);
  JP_ASSIGN_OR_RETURN(const torch::Device device, models::parse_device(options.device));
  JP_ASSIGN_OR_RETURN(auto index, av2::discover_dataset(options.data));
  PredictResult result;
  result.model_description = loaded.description;
  result.worlds = assembly;
  for (const auto& s : index.skipped) result.skipped.push_back({s.path.string(), s.error});
  auto scenarios = index.scenarios;
  if (options.max_scenarios > 0 && static_cast<int64_t>(scenarios.size()) > options.max_scenarios) {
    scenarios.resize(static_cast<size_t>(options.max_scenarios));
  }
  std::unique_ptr<Progress> progress;
  if (options.show_progress) progress = std::make_unique<Progress>("predict", static_cast<int64_t>(scenarios.size()));

  for (size_t begin = 0; begin < scenarios.size(); begin += static_cast<size_t>(options.batch_size)) {
    const size_t end = std::min(scenarios.size(), begin + static_cast<size_t>(options.batch_size));
    auto t0 = Clock::now();
    std::vector<av2::Scenario> loaded_scenarios;
    std::vector<data::SceneTensors> scenes;
    for (size_t i = begin; i < end; ++i) {
      auto files = av2::load_scenario(scenarios[i]);
      if (!files) {
        log::warn("skipping {}: {}", scenarios[i].scenario_id, files.error());
        result.skipped.push_back({scenarios[i].scenario_id, files.error()});
        continue;
      }
      if (options.require_future && !files->scenario.has_future()) {
        ++result.without_future;
        continue;
      }
      auto built = scene::build_simpl_scene(files->scenario, files->map, options.scene);
      if (!built) {
        log::warn("skipping {}: {}", scenarios[i].scenario_id, built.error());
        result.skipped.push_back({scenarios[i].scenario_id, built.error()});
        continue;
      }
      scenes.push_back(data::to_scene_tensors(*built));
      loaded_scenarios.push_back(std::move(files->scenario));
    }
    result.load_seconds += since(t0);
    if (!scenes.empty()) {
      t0 = Clock::now();
      const auto outputs = run_model(*loaded.model, scenes, options.batch_size, device, forward);
      result.forward_seconds += since(t0);
      t0 = Clock::now();
      for (size_t b = 0; b < scenes.size(); ++b) {
        // A scene whose outputs are not finite (a model that diverged on it) is skipped with the
        // reason; the other scenes of the batch are kept.
        if (!all_finite(outputs[b])) {
          const std::string reason = "the model's outputs for this scene are not finite";
          log::warn("skipping {}: {}", scenes[b].scenario_id, reason);
          result.skipped.push_back({scenes[b].scenario_id, reason});
          continue;
        }
        auto marginal = to_marginal_forecast(loaded_scenarios[b], scenes[b], outputs[b]);
        if (!options.with_gt) marginal.gt.reset();
        result.forecasts.push_back(joint::assemble_worlds(marginal, assembly, options.num_worlds));
      }
      result.assemble_seconds += since(t0);
    }
    if (progress) progress->advance(static_cast<int64_t>(end - begin));
  }
  if (progress) progress->finish();
  return result;
}

}  // namespace jp::predict
