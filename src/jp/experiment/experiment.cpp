#include "jp/experiment/experiment.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include <nlohmann/json.hpp>

#include "jp/av2/dataset.h"
#include "jp/core/dir_lock.h"
#include "jp/core/file_util.h"
#include "jp/core/log.h"
#include "jp/data/cache_builder.h"
#include "jp/data/scene_tensors.h"
#include "jp/joint/recombination.h"
#include "jp/models/threads.h"
#include "jp/predict/predict_dataset.h"
#include "jp/predict/predictor.h"
#include "jp/scene/simpl_scene.h"
#include "jp/train/checkpoint.h"
#include "jp/train/trainer.h"

namespace jp::experiment {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::vector<PaperModel> kPaperModels = {
    {"marginal_recombination", "(1) Marginal Recombination", nullptr, "(1) Marginal Recombination"},
    {"joint_loss", "(2) Joint Loss", nullptr, "(2) Joint Loss"},
    {"multi_mlp", "(3) Multi-MLP", nullptr, "(3) Multi-MLP"},
    {"anchor_transformer", "(4) Anchor Point Transformer", nullptr, "(4) Anchor Point Transformer"},
    {"cvae_small_beta", "(5a) CVAE Small Beta", "(5b) CVAE Small Beta, prior mean first",
     "(5) CVAE Small Beta"},
    {"cvae_large_beta", "(6a) CVAE Large Beta", "(6b) CVAE Large Beta, prior mean first",
     "(6) CVAE Large Beta"},
};

namespace {

const PaperModel* find_paper_model(const std::string& name) {
  for (const auto& m : kPaperModels) {
    if (name == m.name) return &m;
  }
  return nullptr;
}

Stat stat_of(const std::vector<double>& values) {
  Stat s;
  s.count = static_cast<int>(values.size());
  if (values.empty()) return s;
  for (double v : values) s.mean += v;
  s.mean /= static_cast<double>(values.size());
  if (values.size() > 1) {
    double ss = 0;
    for (double v : values) ss += (v - s.mean) * (v - s.mean);
    s.std = std::sqrt(ss / static_cast<double>(values.size() - 1));
  }
  return s;
}

// Trains the model of `config` in run_dir, resumes it, or loads a finished run.
Expected<ModelRun> train_or_load(const std::string& name, const train::TrainConfig& config,
                                 const train::Trainer::Data& data, const fs::path& run_dir) {
  ModelRun run;
  run.model = name;
  run.run_dir = run_dir;
  const fs::path last = run_dir / train::kLastCheckpointName;
  std::error_code ec;
  bool resume = false;
  if (fs::exists(last, ec)) {
    JP_ASSIGN_OR_RETURN(auto checkpoint, train::load_checkpoint(last));
    // The same run if everything but the thread count matches (parsed and dumped again, so keys
    // added since the run was written take their defaults).
    auto stored = train::load_train_config_text(checkpoint.config_text, last.string(), {});
    if (!stored) return Error(stored.error());
    stored->run.threads = config.run.threads;
    if (train::dump_train_config(*stored) != train::dump_train_config(config)) {
      return Error(run_dir.string() + ": holds a run of another configuration than " + name +
                   " now asks for; remove it or use another --out");
    }
    if (checkpoint.epoch >= config.run.epochs) {
      auto history = train::read_metrics(run_dir);
      run.status = "loaded";
      run.epochs = checkpoint.epoch;
      if (history && !history->empty()) {
        for (const auto& r : *history) run.train_seconds += r.train_seconds;
        run.final_train_loss = history->back().train_loss;
      }
      log::info("experiment: {}: finished run found in {} ({} epochs)", name, run_dir.string(),
                run.epochs);
      return run;
    }
    resume = true;
  }
  JP_ASSIGN_OR_RETURN(auto trainer, train::Trainer::create(config, data, run_dir, resume));
  log::info("experiment: {}: {} ({} epochs)", name, resume ? "resuming" : "training",
            config.run.epochs);
  JP_ASSIGN_OR_RETURN(auto summary, trainer->run());
  run.status = resume ? "resumed" : "trained";
  run.epochs = summary.epochs_done;
  for (const auto& r : summary.history) run.train_seconds += r.train_seconds;
  if (!summary.history.empty()) run.final_train_loss = summary.history.back().train_loss;
  return run;
}

// Table I row(s) of one model: deterministic models once; generative ones per variant (a: all
// worlds sampled, b: world 1 = prior mean), each over `repeats` sampling seeds.
Expected<std::vector<TableOneRow>> evaluate_model(const std::string& name, const fs::path& ckpt,
                                                  const fs::path& val_data, bool generative,
                                                  const ExperimentOptions& options) {
  const PaperModel* paper = find_paper_model(name);
  std::vector<std::optional<bool>> variants = {std::nullopt};
  if (generative) variants = {false, true};
  std::vector<TableOneRow> rows;
  for (const auto& mean_first : variants) {
    TableOneRow row;
    row.model = name;
    row.generative = generative;
    if (paper != nullptr) {
      row.row = mean_first.value_or(false) && paper->mean_row ? paper->mean_row : paper->row;
    } else {
      row.row = name + (generative ? (mean_first.value_or(false) ? " (b, prior mean)" : " (a)") : "");
    }
    std::vector<double> sfde, sade, amr, acr, fde, ade, mr;
    const int repeats = generative ? std::max(1, options.sample_repeats) : 1;
    for (int seed = 0; seed < repeats; ++seed) {
      predict::PredictOptions p;
      p.checkpoint = ckpt;
      p.data = val_data;
      p.threads = options.threads;
      p.num_worlds = options.num_worlds;
      p.seed = static_cast<uint64_t>(seed);
      p.mean_first = mean_first;
      p.show_progress = false;
      JP_ASSIGN_OR_RETURN(auto predicted, predict::predict_dataset(p));
      JP_ASSIGN_OR_RETURN(auto metrics, eval::evaluate_forecasts(predicted.forecasts));
      const auto& a = metrics.aggregate;
      sfde.push_back(a.min_sfde);
      sade.push_back(a.min_sade);
      amr.push_back(a.actor_mr);
      acr.push_back(a.actor_cr);
      fde.push_back(a.min_fde);
      ade.push_back(a.min_ade);
      mr.push_back(a.miss_rate);
      row.num_scenarios = a.num_scenarios;
    }
    row.min_sfde = stat_of(sfde);
    row.min_sade = stat_of(sade);
    row.actor_mr = stat_of(amr);
    row.actor_cr = stat_of(acr);
    row.min_fde = stat_of(fde);
    row.min_ade = stat_of(ade);
    row.miss_rate = stat_of(mr);
    rows.push_back(std::move(row));
  }
  return rows;
}

struct TimingScene {
  av2::Scenario scenario;
  data::SceneTensors scene;
};

Expected<std::vector<TimingScene>> load_timing_scenes(const fs::path& val_data, int64_t limit) {
  JP_ASSIGN_OR_RETURN(auto index, av2::discover_dataset(val_data));
  std::vector<TimingScene> out;
  for (const auto& files : index.scenarios) {
    if (limit > 0 && static_cast<int64_t>(out.size()) >= limit) break;
    auto loaded = av2::load_scenario(files);
    if (!loaded) continue;
    auto built = scene::build_simpl_scene(loaded->scenario, loaded->map, {});
    if (!built) continue;
    out.push_back({std::move(loaded->scenario), data::to_scene_tensors(*built)});
  }
  if (out.empty()) return Error(val_data.string() + ": no scene to time");
  return out;
}

// Per scene: model forward (batch of one) + world assembly, the median of `repeats` runs.
Expected<eval::TimingFit> time_model(const fs::path& ckpt, const std::vector<TimingScene>& scenes,
                                     const ExperimentOptions& options) {
  JP_ASSIGN_OR_RETURN(auto loaded, predict::load_model(ckpt));
  const auto assembly = loaded.joint ? joint::WorldAssembly::kScene : joint::WorldAssembly::kRecombine;
  models::ForwardOptions forward;
  forward.num_samples = loaded.model->generative() ? options.num_worlds : 0;
  const torch::Device cpu(torch::kCPU);
  torch::manual_seed(0);
  auto once = [&](const TimingScene& s) {
    const auto outputs = predict::run_model(*loaded.model, std::span(&s.scene, 1), 1, cpu, forward);
    auto marginal = predict::to_marginal_forecast(s.scenario, s.scene, outputs[0]);
    return joint::assemble_worlds(marginal, assembly, options.num_worlds).num_worlds;
  };
  once(scenes.front());  // warm-up (allocator, caches)
  std::vector<eval::TimingSample> samples;
  const int repeats = std::max(1, options.timing_repeats);
  for (const auto& s : scenes) {
    std::vector<double> ms;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = Clock::now();
      once(s);
      ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
    std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
    samples.push_back({static_cast<double>(s.scene.num_actors()),
                       static_cast<double>(s.scene.num_lanes()), ms[ms.size() / 2]});
  }
  return eval::fit_timing(samples);
}

// The constant-velocity reference row: one world per scenario, every scored actor extrapolated
// from its last observed state (predict::constant_velocity_forecast).
Expected<TableOneRow> constant_velocity_row(const fs::path& val_data) {
  JP_ASSIGN_OR_RETURN(auto index, av2::discover_dataset(val_data));
  std::vector<eval::Forecast> forecasts;
  for (const auto& files : index.scenarios) {
    auto loaded = av2::load_scenario(files);
    if (!loaded || !loaded->scenario.has_future()) continue;
    forecasts.push_back(predict::constant_velocity_forecast(loaded->scenario));
  }
  JP_ASSIGN_OR_RETURN(auto metrics, eval::evaluate_forecasts(forecasts));
  const auto& a = metrics.aggregate;
  TableOneRow row;
  row.model = "constant_velocity";
  row.row = "Constant velocity (1 world, reference)";
  row.min_sfde = stat_of({a.min_sfde});
  row.min_sade = stat_of({a.min_sade});
  row.actor_mr = stat_of({a.actor_mr});
  row.actor_cr = stat_of({a.actor_cr});
  row.min_fde = stat_of({a.min_fde});
  row.min_ade = stat_of({a.min_ade});
  row.miss_rate = stat_of({a.miss_rate});
  row.num_scenarios = a.num_scenarios;
  return row;
}

nlohmann::ordered_json stat_json(const Stat& s) {
  return {{"mean", s.mean}, {"std", s.std}, {"count", s.count}};
}

Status write_results(const ExperimentResult& result, const ExperimentOptions& options) {
  nlohmann::ordered_json j;
  j["num_worlds"] = options.num_worlds;
  j["data"] = options.data.string();
  j["config_dir"] = options.config_dir.string();
  j["overlay"] = options.overlay.string();
  j["overrides"] = options.overrides;
  j["threads"] = options.threads;
  for (const auto& r : result.runs) {
    j["runs"].push_back({{"model", r.model},
                         {"run_dir", r.run_dir.string()},
                         {"status", r.status},
                         {"epochs", r.epochs},
                         {"train_seconds", r.train_seconds},
                         {"final_train_loss", r.final_train_loss}});
  }
  for (const auto& r : result.table_one) {
    j["table_one"].push_back({{"model", r.model},
                              {"row", r.row},
                              {"generative", r.generative},
                              {"scenarios", r.num_scenarios},
                              {"minSFDE", stat_json(r.min_sfde)},
                              {"minSADE", stat_json(r.min_sade)},
                              {"actorMR", stat_json(r.actor_mr)},
                              {"actorCR", stat_json(r.actor_cr)},
                              {"minFDE_focal", stat_json(r.min_fde)},
                              {"minADE_focal", stat_json(r.min_ade)},
                              {"MR_focal", stat_json(r.miss_rate)}});
  }
  for (const auto& r : result.table_two) {
    j["table_two"].push_back({{"model", r.model},
                              {"row", r.row},
                              {"scenes", r.fit.num_samples},
                              {"mean_ms", r.fit.mean_ms},
                              {"std_ms", r.fit.std_ms},
                              {"gamma_0_ms", r.fit.g0},
                              {"gamma_a_ms", r.fit.ga},
                              {"gamma_l_ms", r.fit.gl},
                              {"r2", r.fit.r2}});
  }
  JP_RETURN_IF_ERROR(write_file_atomic(result.json, j.dump(2) + "\n"));
  return write_file_atomic(result.markdown, tables_markdown(result, options.num_worlds));
}

std::string format_stat(const Stat& s, int digits) {
  char buf[64];
  if (s.count > 1) {
    std::snprintf(buf, sizeof(buf), "%.*f ± %.*f", digits, s.mean, digits, s.std);
  } else {
    std::snprintf(buf, sizeof(buf), "%.*f", digits, s.mean);
  }
  return buf;
}

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

}  // namespace

std::string tables_markdown(const ExperimentResult& result, int num_worlds) {
  std::string md;
  const std::string k = std::to_string(num_worlds);
  md += "## Table I: prediction performance (validation split, K = " + k + ")\n\n";
  md += "| Model | minSFDE (K=" + k + ") | minSADE (K=" + k + ") | actorMR (K=" + k +
        ") | actorCR (K=" + k + ") | scenarios |\n|---|---|---|---|---|---|\n";
  for (const auto& r : result.table_one) {
    md += "| " + r.row + (r.generative ? " †" : "") + " | " + format_stat(r.min_sfde, 3) + " | " +
          format_stat(r.min_sade, 3) + " | " + format_stat(r.actor_mr, 3) + " | " +
          format_stat(r.actor_cr, 4) + " | " + std::to_string(r.num_scenarios) + " |\n";
  }
  md += "\n† generative: mean ± standard deviation over the sampling seeds.\n\n";
  md += "## Table II: inference time per scene (CPU)\n\n";
  md += "| Model | Inference time [ms] | γ0 [ms] | γa [ms/actor] | γl [ms/lane] | R² | scenes |\n"
        "|---|---|---|---|---|---|---|\n";
  for (const auto& r : result.table_two) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.2f ± %.2f", r.fit.mean_ms, r.fit.std_ms);
    char r2[32];
    std::snprintf(r2, sizeof(r2), "%.4f", r.fit.r2);
    md += "| " + r.row + " | " + buf + " | " + sci(r.fit.g0) + " | " + sci(r.fit.ga) + " | " +
          sci(r.fit.gl) + " | " + r2 + " | " + std::to_string(r.fit.num_samples) + " |\n";
  }
  md += "\nT = γ0 + γa·N_a + γl·N_l fitted by least squares over the timed scenes (forward pass at "
        "batch size 1 plus world assembly, median of the repeats).\n";
  return md;
}

Expected<ExperimentResult> run_experiment(const ExperimentOptions& options) {
  if (options.models.empty()) return Error("experiment: no models given");
  if (options.num_worlds < 1) return Error("experiment: K must be >= 1");
  const int threads = models::resolve_threads(options.threads);
  models::set_num_threads(threads);
  // Every configuration first, so that a typo fails before hours of training.
  std::vector<train::TrainConfig> configs;
  for (const auto& name : options.models) {
    // An explicit folder must hold the file; by default the paper configurations are the ones
    // embedded in the binary (train/embedded_configs.h), found from any working directory.
    std::string file = "paper/" + name;
    if (!options.config_dir.empty()) {
      file = (options.config_dir / (name + ".yaml")).string();
      std::error_code ec;
      if (!fs::is_regular_file(file, ec)) {
        return Error("experiment: model '" + name + "': no configuration " + file);
      }
    }
    std::vector<std::string> files = {file};
    if (!options.overlay.empty()) files.push_back(options.overlay.string());
    auto overrides = options.overrides;
    overrides.push_back("run.threads=" + std::to_string(threads));
    JP_ASSIGN_OR_RETURN(auto config, train::load_train_config_layers(files, overrides));
    configs.push_back(config);
  }
  // One experiment per results folder; its runs are locked again by their trainers.
  JP_ASSIGN_OR_RETURN(const DirLock lock, DirLock::acquire(options.out, "experiment folder"));
  std::error_code ec;
  for (const char* split : {"train", "val"}) {
    if (!fs::is_directory(options.data / split, ec)) {
      return Error(options.data.string() + ": needs train/ and val/ splits");
    }
  }
  const fs::path val_data = options.data / "val";
  if (data::is_scene_cache(val_data)) {
    return Error(val_data.string() + ": evaluation needs the AV2 scenario files of the val split");
  }
  JP_ASSIGN_OR_RETURN(auto timing_scenes, load_timing_scenes(val_data, options.max_timing_scenes));
  {
    // The Table II fit needs >= 3 scenes of varied size: found out now, not after the training.
    std::vector<eval::TimingSample> design;
    for (const auto& s : timing_scenes) {
      design.push_back({static_cast<double>(s.scene.num_actors()),
                        static_cast<double>(s.scene.num_lanes()), 0.0});
    }
    if (auto fit = eval::fit_timing(design); !fit) {
      return Error("experiment: the " + std::to_string(timing_scenes.size()) +
                   " timing scenes cannot give Table II (" + fit.error() +
                   "); raise --timing-scenes (0: every validation scene)");
    }
  }
  JP_ASSIGN_OR_RETURN(const fs::path train_cache,
                      data::prepare_split_cache(options.data, "train", options.out / "cache", threads));
  JP_ASSIGN_OR_RETURN(const fs::path val_cache,
                      data::prepare_split_cache(options.data, "val", options.out / "cache", threads));
  if (train_cache.empty() || val_cache.empty()) {
    return Error(options.data.string() + ": needs train/ and val/ splits");
  }

  ExperimentResult result;
  result.markdown = options.out / "tables.md";
  result.json = options.out / "results.json";
  JP_ASSIGN_OR_RETURN(auto reference_row, constant_velocity_row(val_data));
  result.table_one.push_back(std::move(reference_row));
  for (size_t i = 0; i < options.models.size(); ++i) {
    const auto& name = options.models[i];
    const fs::path run_dir = options.out / "runs" / name;
    JP_ASSIGN_OR_RETURN(auto run, train_or_load(name, configs[i], {train_cache, val_cache}, run_dir));
    result.runs.push_back(run);
    const fs::path ckpt = run_dir / train::kLastCheckpointName;
    const bool generative = configs[i].model.kind == "cvae";
    log::info("experiment: {}: evaluating on {}", name, val_data.string());
    JP_ASSIGN_OR_RETURN(auto rows, evaluate_model(name, ckpt, val_data, generative, options));
    for (auto& r : rows) result.table_one.push_back(std::move(r));
    log::info("experiment: {}: timing {} scenes", name, timing_scenes.size());
    JP_ASSIGN_OR_RETURN(auto fit, time_model(ckpt, timing_scenes, options));
    const PaperModel* paper = find_paper_model(name);
    result.table_two.push_back({name, paper ? std::string(paper->timing_row) : name, fit});
    JP_RETURN_IF_ERROR(write_results(result, options));  // partial results survive a later failure
  }
  return result;
}

}  // namespace jp::experiment
