#include "jp/predict/predict_dataset.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "jp/av2/dataset.h"
#include "jp/av2/scenario_source.h"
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
  PredictorOptions opened;
  opened.device = options.device;
  opened.threads = options.threads;
  opened.precision = options.precision;
  opened.batch_size = options.batch_size;
  opened.scene = options.scene;
  JP_ASSIGN_OR_RETURN(Predictor predictor, Predictor::open(options.checkpoint, opened));
  return predict_dataset(predictor, options);
}

Expected<PredictResult> predict_dataset(Predictor& predictor, const PredictOptions& options) {
  WorldsOptions worlds;
  worlds.assembly = options.worlds;
  worlds.num_worlds = options.num_worlds;
  worlds.mean_first = options.mean_first;
  worlds.with_gt = options.with_gt;
  auto assembly = predictor.resolve(worlds);
  if (!assembly) return Error("predict: " + assembly.error());
  if (*assembly == joint::WorldAssembly::kScene && !predictor.joint()) {
    log::warn("predict: {} was trained with the marginal loss; its scene probabilities (pooled "
              "mode scores) were never trained", options.checkpoint.string());
  }
  JP_ASSIGN_OR_RETURN(auto source,
                      av2::ScenarioSource::open(options.data, {options.max_scenarios}));
  PredictResult result;
  result.model_description = predictor.description();
  result.worlds = *assembly;
  for (const auto& s : source.skipped()) result.skipped.push_back({s.path.string(), s.error});
  const auto& scenarios = source.files();
  std::unique_ptr<Progress> progress;
  if (options.show_progress) progress = std::make_unique<Progress>("predict", source.size());

  // One seeded stream of latent samples over the whole data set: the first batch seeds it.
  worlds.seed = options.seed;
  const size_t batch = static_cast<size_t>(predictor.options().batch_size);
  for (size_t begin = 0; begin < scenarios.size(); begin += batch) {
    const size_t end = std::min(scenarios.size(), begin + batch);
    auto t0 = Clock::now();
    std::vector<av2::LoadedScenario> loaded;
    for (size_t i = begin; i < end; ++i) {
      auto files = source.load(static_cast<int64_t>(i));
      if (!files) {
        source.skip(static_cast<int64_t>(i), files.error());
        result.skipped.push_back({scenarios[i].scenario_id, files.error()});
        continue;
      }
      if (options.require_future && !files->scenario.has_future()) {
        ++result.without_future;
        continue;
      }
      loaded.push_back(std::move(files).value());
    }
    result.load_seconds += since(t0);
    if (!loaded.empty()) {
      std::vector<ScenarioInput> inputs;
      for (const auto& l : loaded) inputs.push_back({&l.scenario, &l.map});
      PredictTimings timings;
      auto predictions = predictor.predict(inputs, worlds, &timings);
      worlds.seed.reset();  // the following batches continue the stream
      result.load_seconds += timings.preprocess;
      result.forward_seconds += timings.forward;
      result.assemble_seconds += timings.assemble;
      for (size_t b = 0; b < predictions.size(); ++b) {
        if (!predictions[b]) {
          // A scene the preprocessing refuses, or whose outputs are not finite (a model that
          // diverged on it): skipped with the reason; the batch's other scenes are kept.
          log::warn("skipping {}: {}", loaded[b].scenario.scenario_id, predictions[b].error());
          result.skipped.push_back({loaded[b].scenario.scenario_id, predictions[b].error()});
          continue;
        }
        result.forecasts.push_back(std::move(predictions[b]).value());
      }
    }
    if (progress) progress->advance(static_cast<int64_t>(end - begin));
  }
  if (progress) progress->finish();
  return result;
}

}  // namespace jp::predict
