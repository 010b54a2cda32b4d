#include "jp/experiment/experiment.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include <nlohmann/json.hpp>

#include "jp/av2/dataset.h"
#include "jp/av2/scenario_source.h"
#include "jp/av2/submission.h"
#include "jp/core/dir_lock.h"
#include "jp/core/file_util.h"
#include "jp/core/log.h"
#include "jp/data/cache_builder.h"
#include "jp/data/scene_tensors.h"
#include "jp/eval/consistency.h"
#include "jp/joint/recombination.h"
#include "jp/models/device.h"
#include "jp/models/threads.h"
#include "jp/predict/predict_dataset.h"
#include "jp/predict/predictor.h"
#include "jp/scene/simpl_scene.h"
#include "jp/serialize/checkpoint.h"
#include "jp/serialize/file_digest.h"
#include "jp/train/embedded_configs.h"
#include "jp/train/trainer.h"
#include "jp/train/warm_start.h"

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
    JP_ASSIGN_OR_RETURN(auto checkpoint, serialize::load_checkpoint(last));
    // The same run if everything but the thread count matches (parsed and dumped again, so keys
    // added since the run was written take their defaults).
    auto stored = train::load_train_config_text(checkpoint.config_text, last.string(), {});
    if (!stored) return Error(stored.error());
    // Where and how fast it runs does not change the run: threads, device, loader workers.
    stored->run.threads = config.run.threads;
    stored->run.device = config.run.device;
    stored->run.workers = config.run.workers;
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
using Labels = std::map<std::string, eval::InteractionOutcome>;

// Table I metrics of one evaluation (one sampling seed) appended to the per-seed lists.
struct RowSamples {
  std::vector<double> sfde, sade, amr, acr, fde, ade, mr, contradictory, best_true, both, spread;
  int scenarios = 0;
  int interaction_scenarios = 0;
};

Status add_samples(std::span<const eval::Forecast> forecasts, const Labels& labels, RowSamples* out) {
  JP_ASSIGN_OR_RETURN(auto metrics, eval::evaluate_forecasts(forecasts));
  const auto& a = metrics.aggregate;
  out->sfde.push_back(a.min_sfde);
  out->sade.push_back(a.min_sade);
  out->amr.push_back(a.actor_mr);
  out->acr.push_back(a.actor_cr);
  out->fde.push_back(a.min_fde);
  out->ade.push_back(a.min_ade);
  out->mr.push_back(a.miss_rate);
  out->scenarios = a.num_scenarios;
  double spread = 0.0;
  for (const auto& f : forecasts) spread += eval::world_spread(f);
  out->spread.push_back(forecasts.empty() ? 0.0 : spread / static_cast<double>(forecasts.size()));
  JP_ASSIGN_OR_RETURN(auto c, eval::evaluate_consistency(forecasts, metrics.scenarios, labels));
  out->interaction_scenarios = c.num_scenarios;
  if (c.num_scenarios > 0) {
    out->contradictory.push_back(c.contradictory_world_share);
    out->best_true.push_back(c.best_world_true_rate);
    out->both.push_back(c.both_outcomes_share);
  }
  return Status::ok();
}

void fill_row(const RowSamples& s, TableOneRow* row) {
  row->min_sfde = stat_of(s.sfde);
  row->min_sade = stat_of(s.sade);
  row->actor_mr = stat_of(s.amr);
  row->actor_cr = stat_of(s.acr);
  row->min_fde = stat_of(s.fde);
  row->min_ade = stat_of(s.ade);
  row->miss_rate = stat_of(s.mr);
  row->contradictory = stat_of(s.contradictory);
  row->best_world_true = stat_of(s.best_true);
  row->both_outcomes = stat_of(s.both);
  row->world_spread = stat_of(s.spread);
  row->num_scenarios = s.scenarios;
  row->interaction_scenarios = s.interaction_scenarios;
}

struct ModelEvaluation {
  std::vector<TableOneRow> rows;
  std::vector<eval::Forecast> first;  // the forecasts of the first evaluation (seed 0, variant a)
};

// What one evaluation or submission of a model predicts: `data` with sampling seed `seed`.
predict::PredictOptions predict_options(const fs::path& ckpt, const fs::path& data, int seed,
                                        std::optional<bool> mean_first,
                                        const ExperimentOptions& options) {
  predict::PredictOptions p;
  p.checkpoint = ckpt;
  p.data = data;
  p.threads = options.threads;
  p.device = options.device;
  p.num_worlds = options.num_worlds;
  p.seed = static_cast<uint64_t>(seed);
  p.mean_first = mean_first;
  p.show_progress = false;
  return p;
}

Expected<ModelEvaluation> evaluate_model(const std::string& name, Predictor& predictor,
                                         const fs::path& ckpt, const fs::path& val_data,
                                         bool generative,
                                         const Labels& labels, const ExperimentOptions& options) {
  ModelEvaluation evaluation;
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
    RowSamples samples;
    const int repeats = generative ? std::max(1, options.sample_repeats) : 1;
    for (int seed = 0; seed < repeats; ++seed) {
      const auto p = predict_options(ckpt, val_data, seed, mean_first, options);
      JP_ASSIGN_OR_RETURN(auto predicted, predict::predict_dataset(predictor, p));
      JP_RETURN_IF_ERROR(add_samples(predicted.forecasts, labels, &samples));
      if (evaluation.first.empty()) evaluation.first = std::move(predicted.forecasts);
    }
    fill_row(samples, &row);
    evaluation.rows.push_back(std::move(row));
  }
  return evaluation;
}

// The model's multi-world submissions for the test split (ExperimentOptions::submissions).
Status write_submissions(const std::string& name, Predictor& predictor, const fs::path& ckpt,
                         const fs::path& test_data, bool generative,
                         const ExperimentOptions& options,
                         std::vector<SubmissionFile>* files) {
  std::vector<std::optional<bool>> variants = {std::nullopt};
  if (generative) variants = {false, true};
  for (const auto& mean_first : variants) {
    const int seeds = generative ? std::max(1, options.sample_repeats) : 1;
    for (int seed = 0; seed < seeds; ++seed) {
      auto p = predict_options(ckpt, test_data, seed, mean_first, options);
      p.with_gt = false;
      JP_ASSIGN_OR_RETURN(auto predicted, predict::predict_dataset(predictor, p));
      if (predicted.forecasts.empty()) {
        return Error(test_data.string() + ": no test scenario could be predicted for " + name);
      }
      std::vector<av2::ScenarioSubmission> rows;
      rows.reserve(predicted.forecasts.size());
      for (const auto& f : predicted.forecasts) {
        rows.push_back({f.scenario_id, f.track_ids, f.probs, f.pred_W});
      }
      SubmissionFile file;
      file.model = name;
      if (mean_first) file.variant = *mean_first ? "b" : "a";
      file.seed = seed;
      file.file = options.submissions /
                  (name + (generative ? "_" + file.variant + "_seed" + std::to_string(seed) : "") +
                   ".parquet");
      JP_ASSIGN_OR_RETURN(auto stats, av2::write_submission(file.file, rows,
                                                            av2::SubmissionKind::kMultiWorld));
      file.scenarios = stats.num_scenarios;
      file.rows = stats.num_rows;
      if (!predicted.skipped.empty()) {
        log::warn("experiment: {}: {} test scenarios skipped in {} (first: {}: {})", name,
                  predicted.skipped.size(), file.file.string(), predicted.skipped.front().what,
                  predicted.skipped.front().reason);
      }
      files->push_back(std::move(file));
    }
  }
  return {};
}

struct TimingScene {
  av2::Scenario scenario;
  data::SceneTensors scene;
};

Expected<std::vector<TimingScene>> load_timing_scenes(const fs::path& val_data, int64_t limit) {
  JP_ASSIGN_OR_RETURN(auto source, av2::ScenarioSource::open(val_data));
  std::vector<TimingScene> out;
  for (int64_t i = 0; i < source.size(); ++i) {
    if (limit > 0 && static_cast<int64_t>(out.size()) >= limit) break;
    auto loaded = source.load(i);
    if (!loaded) {
      source.skip(i, loaded.error());
      continue;
    }
    auto built = scene::build_simpl_scene(loaded->scenario, loaded->map, {});
    if (!built) {
      source.skip(i, built.error());
      continue;
    }
    out.push_back({std::move(loaded->scenario), data::to_scene_tensors(*built)});
  }
  if (out.empty()) return Error(val_data.string() + ": no scene to time");
  return out;
}

// Per scene: model forward (batch of one) + world assembly, the median of `repeats` runs.
Expected<eval::TimingFit> time_model(Predictor& predictor, const std::vector<TimingScene>& scenes,
                                     const ExperimentOptions& options) {
  const auto assembly =
      predictor.joint() ? joint::WorldAssembly::kScene : joint::WorldAssembly::kRecombine;
  models::ForwardOptions forward;
  forward.num_samples = predictor.generative() ? options.num_worlds : 0;
  JP_ASSIGN_OR_RETURN(const torch::Device device, models::parse_device(options.device));
  torch::manual_seed(0);
  auto once = [&](const TimingScene& s) {
    const auto outputs =
        predict::run_model(predictor.model(), std::span(&s.scene, 1), 1, device, forward);
    auto marginal = predict::to_marginal_forecast(s.scenario, s.scene, outputs[0]);
    return joint::assemble_worlds(marginal, assembly, options.num_worlds).num_worlds;
  };
  once(scenes.front());  // warm-up (allocator, caches)
  std::vector<eval::TimingSample> samples;
  const int repeats = std::max(1, options.timing_repeats);
  for (const auto& s : scenes) {
    std::vector<double> ms;
    for (int r = 0; r < repeats; ++r) {
      // A GPU runs the forward asynchronously: the clock starts on an idle device and stops once
      // its work is done (the world assembly reads the results on the host).
      models::synchronize(device);
      const auto t0 = Clock::now();
      once(s);
      models::synchronize(device);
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
Expected<TableOneRow> constant_velocity_row(const fs::path& val_data, const Labels& labels) {
  JP_ASSIGN_OR_RETURN(auto source, av2::ScenarioSource::open(val_data));
  std::vector<eval::Forecast> forecasts;
  JP_RETURN_IF_ERROR(source.for_each([&](int64_t, av2::LoadedScenario& loaded) -> Status {
    if (loaded.scenario.has_future()) {
      forecasts.push_back(predict::constant_velocity_forecast(loaded.scenario));
    }
    return {};
  }));
  RowSamples samples;
  JP_RETURN_IF_ERROR(add_samples(forecasts, labels, &samples));
  TableOneRow row;
  row.model = "constant_velocity";
  row.row = "Constant velocity (1 world, reference)";
  fill_row(samples, &row);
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
  j["device"] = options.device;
  j["device_name"] = result.device_name;
  for (const auto& s : result.submissions) {
    j["submissions"].push_back({{"model", s.model},
                                {"variant", s.variant},
                                {"seed", s.seed},
                                {"file", s.file.string()},
                                {"scenarios", s.scenarios},
                                {"rows", s.rows}});
  }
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
                              {"MR_focal", stat_json(r.miss_rate)},
                              {"interaction_scenarios", r.interaction_scenarios},
                              {"contradictory_world_share", stat_json(r.contradictory)},
                              {"best_world_true_outcome", stat_json(r.best_world_true)},
                              {"both_outcomes_share", stat_json(r.both_outcomes)},
                              {"world_spread_m", stat_json(r.world_spread)}});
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
  // The scene-consistency columns when the validation split has interaction labels.
  const bool consistency = std::any_of(result.table_one.begin(), result.table_one.end(),
                                       [](const TableOneRow& r) { return r.interaction_scenarios > 0; });
  std::vector<std::string> columns = {"Model",           "minSFDE (K=" + k + ")",
                                      "minSADE (K=" + k + ")", "actorMR (K=" + k + ")",
                                      "actorCR (K=" + k + ")", "focal minFDE (K=" + k + ")",
                                      "world spread [m]"};
  if (consistency) {
    columns.insert(columns.end(), {"contradictory worlds", "best world's outcome right",
                                   "both outcomes"});
  }
  columns.push_back("scenarios");
  for (const auto& c : columns) md += "| " + c + " ";
  md += "|\n";
  for (size_t c = 0; c < columns.size(); ++c) md += "|---";
  md += "|\n";
  for (const auto& r : result.table_one) {
    md += "| " + r.row + (r.generative ? " †" : "") + " | " + format_stat(r.min_sfde, 3) + " | " +
          format_stat(r.min_sade, 3) + " | " + format_stat(r.actor_mr, 3) + " | " +
          format_stat(r.actor_cr, 4) + " | " + format_stat(r.min_fde, 3) + " | " +
          format_stat(r.world_spread, 2) + " | ";
    if (consistency) {
      md += format_stat(r.contradictory, 3) + " | " + format_stat(r.best_world_true, 3) + " | " +
            format_stat(r.both_outcomes, 3) + " | ";
    }
    md += std::to_string(r.num_scenarios) + " |\n";
  }
  if (consistency) {
    int labelled = 0;
    for (const auto& r : result.table_one) labelled = std::max(labelled, r.interaction_scenarios);
    md += "\nScene consistency over the " + std::to_string(labelled) +
          " labelled interaction scenes (docs/evaluation.md): the share of worlds in which both "
          "actors of the interaction claim the conflict point at once, the share of scenes whose "
          "best world follows the true order, and the share whose worlds hold both orders.\n";
  }
  md += "\nWorld spread: the mean distance between the final positions of two worlds, over the "
        "scored actors and the scenes (0 for one world).\n";
  md += "\n† generative: mean ± standard deviation over the sampling seeds.\n\n";
  md += "## Training\n\n| Run | status | epochs | training time [s] | final training loss |\n"
        "|---|---|---|---|---|\n";
  for (const auto& r : result.runs) {
    char buf[128];
    std::snprintf(buf, sizeof(buf), "| %s | %s | %lld | %.0f | %.4f |\n", r.model.c_str(),
                  r.status.c_str(), static_cast<long long>(r.epochs), r.train_seconds,
                  r.final_train_loss);
    md += buf;
  }
  md += "\nTraining time: the trainer's seconds in its epochs (validation excluded), as recorded in "
        "each run's metrics.jsonl; a loaded run reports the time of the call that trained it.\n\n";
  md += "## Table II: inference time per scene (" +
        (result.device_name.empty() ? std::string("CPU") : result.device_name) + ")\n\n";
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
  // An unusable device is an error before anything is read or trained.
  auto device = models::parse_device(options.device);
  if (!device) return Error("experiment: --device: " + device.error());
  const int threads = models::resolve_threads(options.threads);
  models::set_num_threads(threads);
  // Every configuration first, so that a typo fails before hours of training.
  std::vector<train::TrainConfig> configs;
  for (const auto& name : options.models) {
    // An explicit folder must hold the file; by default the paper configurations are the ones
    // embedded in the binary (train/embedded_configs.h), found from any working directory.
    // --configs names a folder on disk or an embedded one (e.g. "study", configs/study/).
    std::string file = "paper/" + name;
    if (!options.config_dir.empty()) {
      std::error_code ec;
      if (fs::is_directory(options.config_dir, ec)) {
        file = (options.config_dir / (name + ".yaml")).string();
        if (!fs::is_regular_file(file, ec)) {
          return Error("experiment: model '" + name + "': no configuration " + file);
        }
      } else {
        file = (options.config_dir / name).generic_string();
        if (auto found = train::resolve_config(file); !found) {
          return Error("experiment: model '" + name + "': --configs " +
                       options.config_dir.string() + " is neither a folder nor an embedded one "
                       "holding " + name + " (" + found.error() + ")");
        }
      }
    }
    std::vector<std::string> files = {file};
    if (!options.overlay.empty()) files.push_back(options.overlay.string());
    auto overrides = options.overrides;
    overrides.push_back("run.threads=" + std::to_string(threads));
    overrides.push_back("run.device=" + options.device);
    JP_ASSIGN_OR_RETURN(auto config, train::load_train_config_layers(files, overrides));
    configs.push_back(config);
  }
  for (const auto& [flag, model] : {std::pair{"--warm-start", &options.warm_start_from},
                                    std::pair{"--second-seed", &options.second_seed_model}}) {
    if (!model->empty() &&
        std::find(options.models.begin(), options.models.end(), *model) == options.models.end()) {
      return Error("experiment: " + std::string(flag) + " " + *model + " is not among --models");
    }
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
  const fs::path test_data = options.data / "test";
  std::optional<DirLock> submissions_lock;  // one writer of the submissions folder
  if (!options.submissions.empty()) {
    if (!fs::is_directory(test_data, ec)) {
      return Error(options.data.string() + ": --submissions needs a test/ split");
    }
    if (data::is_scene_cache(test_data)) {
      return Error(test_data.string() + ": submissions need the AV2 scenario files of the test split");
    }
    JP_ASSIGN_OR_RETURN(DirLock locked, DirLock::acquire(options.submissions, "submissions folder"));
    submissions_lock.emplace(std::move(locked));
  }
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
  result.device_name = models::device_name(*device);
  result.markdown = options.out / "tables.md";
  result.json = options.out / "results.json";
  JP_ASSIGN_OR_RETURN(const auto val_index, av2::discover_dataset(val_data));
  JP_ASSIGN_OR_RETURN(const Labels labels, eval::read_interaction_outcomes(val_index));
  JP_ASSIGN_OR_RETURN(auto reference_row, constant_velocity_row(val_data, labels));
  result.table_one.push_back(std::move(reference_row));
  // The models to train: the listed ones, then the second-seed run when asked for.
  struct Job {
    std::string name;        // run folder under runs/
    std::string model;       // the configuration it trains
    size_t config_index;     // into configs
    std::string row_suffix;  // non-empty for the second-seed run
  };
  std::vector<Job> jobs;
  for (size_t i = 0; i < options.models.size(); ++i) {
    jobs.push_back({options.models[i], options.models[i], i, ""});
  }
  if (!options.second_seed_model.empty()) {
    const auto it = std::find(options.models.begin(), options.models.end(), options.second_seed_model);
    const size_t i = static_cast<size_t>(it - options.models.begin());
    train::TrainConfig copy = configs[i];
    copy.run.seed = configs[i].run.seed + 1;
    configs.push_back(copy);
    jobs.push_back({*it + "_seed2", *it, configs.size() - 1, ", seed 2"});
  }
  const bool warm = !options.warm_start_from.empty();
  bool source_done = false;
  for (const Job& job : jobs) {
    const auto& name = job.name;
    train::TrainConfig& config = configs[job.config_index];
    const fs::path run_dir = options.out / "runs" / name;
    if (warm && source_done && job.model != options.warm_start_from) {
      // Started from the source model's weights; the file's hash makes it part of the run's
      // identity, so a retrained source means a new run, not a silently reused one.
      const fs::path source = options.out / "runs" / options.warm_start_from / train::kLastCheckpointName;
      JP_ASSIGN_OR_RETURN(const std::string sha, serialize::sha256_file_hex(source));
      config.init.checkpoint = source.string();
      config.init.partial = true;
      config.init.sha256 = sha;
    }
    JP_ASSIGN_OR_RETURN(auto run, train_or_load(name, config, {train_cache, val_cache}, run_dir));
    result.runs.push_back(run);
    if (warm && name == options.warm_start_from) source_done = true;
    const fs::path ckpt = run_dir / train::kLastCheckpointName;
    const bool generative = config.model.kind == models::ModelKind::kCvae;
    log::info("experiment: {}: evaluating on {}", name, val_data.string());
    // One open model for the evaluations, the submissions and the timing.
    PredictorOptions opened;
    opened.device = options.device;
    opened.threads = options.threads;
    JP_ASSIGN_OR_RETURN(Predictor predictor, Predictor::open(ckpt, opened));
    JP_ASSIGN_OR_RETURN(auto evaluation, evaluate_model(job.model, predictor, ckpt, val_data,
                                                        generative, labels, options));
    if (result.figure_scenario_id.empty()) {
      if (const auto* f = eval::most_spread_forecast(evaluation.first, labels)) {
        result.figure_scenario_id = f->scenario_id;
      }
    }
    for (auto& f : evaluation.first) {
      if (f.scenario_id != result.figure_scenario_id) continue;
      result.figures.push_back({name, evaluation.rows.front().row + job.row_suffix, std::move(f)});
      break;
    }
    for (auto& r : evaluation.rows) {
      r.model = name;
      r.row += job.row_suffix;
      result.table_one.push_back(std::move(r));
    }
    if (!options.submissions.empty() && job.row_suffix.empty()) {
      log::info("experiment: {}: submissions for {}", name, test_data.string());
      JP_RETURN_IF_ERROR(write_submissions(name, predictor, ckpt, test_data, generative, options,
                                           &result.submissions));
    }
    if (!job.row_suffix.empty()) {  // the seed repeat is not timed again
      JP_RETURN_IF_ERROR(write_results(result, options));
      continue;
    }
    log::info("experiment: {}: timing {} scenes", name, timing_scenes.size());
    JP_ASSIGN_OR_RETURN(auto fit, time_model(predictor, timing_scenes, options));
    const PaperModel* paper = find_paper_model(job.model);
    result.table_two.push_back({name, paper ? std::string(paper->timing_row) : name, fit});
    JP_RETURN_IF_ERROR(write_results(result, options));  // partial results survive a later failure
  }
  return result;
}

}  // namespace jp::experiment
