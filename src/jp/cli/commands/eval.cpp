// `jointpred eval --predictions FILE --data DIR [--json OUT]` or
// `jointpred eval --checkpoint F --data DIR [--worlds auto|recombine|naive|scene] [--json OUT]` or
// `jointpred eval --baseline constant-velocity --data DIR`: the AV2
// multi-world metrics (minSADE, minSFDE, actorMR, actorCR, brier-minSFDE) and the single-agent
// metrics of the focal agent (minADE, minFDE, MR, brier-minFDE), scenario-averaged at K worlds,
// as a table like the paper's Table I, and as JSON. Ground truth always comes from the scenario
// files in DIR; predictions for unknown scenarios or tracks are errors. Scenarios without ground
// truth (test split) and scenarios whose file or ground truth is broken are left out, counted
// and named, and the summary says how many scenarios the metrics cover (--strict: an error).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "jp/av2/dataset.h"
#include "jp/cli/command.h"
#include "jp/core/file_util.h"
#include "jp/core/log.h"
#include "jp/eval/consistency.h"
#include "jp/eval/forecast_json.h"
#include "jp/eval/metrics.h"
#include "jp/predict/predict_dataset.h"
#include "jp/predict/predictor.h"

namespace jp::cli {

namespace {

struct EvalCliOptions {
  std::string predictions;
  std::string checkpoint;
  std::string data;
  std::string json_out;
  std::string baseline;  // constant-velocity: score the baseline instead of a model
  std::string worlds = "auto";
  int num_worlds = 6;
  uint64_t seed = 0;
  int threads = 1;
  std::string device = "cpu";
  std::string precision = "fp32";
  bool strict = false;  // a scenario left out is an error
};

// What the metrics cover: the scenarios given (forecasts, or scenarios of DIR with --checkpoint)
// and those left out, each with its reason.
struct Coverage {
  int64_t given = 0;
  int64_t without_truth = 0;  // no future rows (test split): nothing to evaluate against
  struct Skip {
    std::string scenario;
    std::string reason;
  };
  std::vector<Skip> broken;       // the scenario or its ground truth is broken
  std::vector<Skip> unpredicted;  // predict skipped it (--checkpoint) / no forecast for it
};

// The scored ground truth of `scenario` aligned to `forecast`'s tracks. Errors: the forecast does
// not fit the scenario (its tracks) — a mismatch of the two inputs, always fatal.
Status align_ground_truth(eval::Forecast& forecast, const av2::Scenario& scenario) {
  std::set<std::string> scored;
  for (const auto* track : scenario.scored_tracks()) scored.insert(track->track_id);
  for (const auto& id : forecast.track_ids) {
    if (!scored.count(id)) {
      return Error(forecast.scenario_id + ": track " + id + " is not a scored track of the scenario");
    }
  }
  if (scored.size() != forecast.track_ids.size()) {
    return Error(forecast.scenario_id + ": " + std::to_string(forecast.track_ids.size()) +
                 " predicted tracks but the scenario has " + std::to_string(scored.size()) +
                 " scored tracks");
  }
  if (forecast.track_ids.front() != scenario.focal_track_id) {
    return Error(forecast.scenario_id + ": the first track must be the focal track " +
                 scenario.focal_track_id);
  }
  const auto gt = predict::scored_ground_truth(scenario);
  // scored_ground_truth follows scored_tracks() order; reorder to the forecast's.
  std::unordered_map<std::string, size_t> row;
  const auto tracks = scenario.scored_tracks();
  for (size_t i = 0; i < tracks.size(); ++i) row[tracks[i]->track_id] = i;
  eval::GroundTruth aligned;
  const size_t steps = static_cast<size_t>(forecast.num_steps);
  aligned.positions_W.resize(forecast.track_ids.size() * steps * 2);
  aligned.valid.resize(forecast.track_ids.size() * steps);
  for (size_t a = 0; a < forecast.track_ids.size(); ++a) {
    const size_t r = row[forecast.track_ids[a]];
    std::copy_n(gt->positions_W.begin() + static_cast<std::ptrdiff_t>(r * steps * 2), steps * 2,
                aligned.positions_W.begin() + static_cast<std::ptrdiff_t>(a * steps * 2));
    std::copy_n(gt->valid.begin() + static_cast<std::ptrdiff_t>(r * steps), steps,
                aligned.valid.begin() + static_cast<std::ptrdiff_t>(a * steps));
  }
  forecast.gt = std::move(aligned);
  return {};
}

// Replaces each forecast's ground truth by the scenario file's (the same scenario-id rule as
// `predict`: the id in the file must match the folder). Scenarios without a future (test split)
// and scenarios whose file or ground truth is broken are left out and counted; with `strict`
// either is an error. Forecasts for scenarios or tracks DIR does not have are always errors.
std::vector<eval::Forecast> with_ground_truth(std::vector<eval::Forecast> forecasts,
                                              const std::string& data_dir, bool strict,
                                              Coverage* coverage) {
  auto index = av2::discover_dataset(data_dir);
  if (!index) throw CommandError(index.error());
  std::unordered_map<std::string, const av2::ScenarioFiles*> by_id;
  for (const auto& files : index->scenarios) by_id[files.scenario_id] = &files;
  std::vector<eval::Forecast> kept;
  std::set<std::string> seen;
  const auto leave_out = [&](std::vector<Coverage::Skip>& list, const std::string& id,
                             const std::string& reason) {
    if (strict) throw CommandError(id + ": " + reason + " (--strict)");
    log::warn("eval: leaving out {}: {}", id, reason);
    list.push_back({id, reason});
  };
  for (auto& forecast : forecasts) {
    const auto found = by_id.find(forecast.scenario_id);
    if (found == by_id.end()) {
      throw CommandError("predictions for scenario " + forecast.scenario_id + " which is not in " +
                         data_dir);
    }
    if (!seen.insert(forecast.scenario_id).second) {
      throw CommandError("two forecasts for scenario " + forecast.scenario_id);
    }
    auto scenario = av2::load_scenario_file(*found->second);
    if (!scenario) {
      leave_out(coverage->broken, forecast.scenario_id, scenario.error());
      continue;
    }
    if (!scenario->has_future()) {
      if (strict) {
        throw CommandError(forecast.scenario_id + ": no ground truth (test split) (--strict)");
      }
      ++coverage->without_truth;
      continue;
    }
    forecast.gt.reset();  // the prediction itself must be valid: a bad one is always an error
    if (Status valid = eval::validate(forecast); !valid) throw CommandError(valid.message());
    if (Status aligned = align_ground_truth(forecast, *scenario); !aligned) {
      throw CommandError(aligned.message());
    }
    eval::ForecastChecks checks;
    checks.require_gt = true;
    if (Status valid = eval::validate(forecast, checks); !valid) {
      leave_out(coverage->broken, forecast.scenario_id, valid.message());
      continue;
    }
    kept.push_back(std::move(forecast));
  }
  return kept;
}

nlohmann::ordered_json to_json(const eval::AggregateMetrics& m) {
  nlohmann::ordered_json j;
  j["num_scenarios"] = m.num_scenarios;
  j["num_actors"] = m.num_actors;
  j["multi_world"] = {{"minSADE", m.min_sade},
                      {"minSFDE", m.min_sfde},
                      {"actorMR", m.actor_mr},
                      {"actorCR", m.actor_cr},
                      {"brierMinSFDE", m.brier_min_sfde},
                      {"actorMR_scenario_mean", m.actor_mr_scenario_mean},
                      {"actorCR_scenario_mean", m.actor_cr_scenario_mean},
                      {"minSADE_independent", m.min_sade_independent},
                      {"brierMinSFDE_independent", m.brier_min_sfde_independent},
                      {"actorCR_min_over_worlds", m.actor_cr_min_over_worlds}};
  j["single_agent"] = {{"minADE", m.min_ade},
                       {"minFDE", m.min_fde},
                       {"MR", m.miss_rate},
                       {"brierMinFDE", m.brier_min_fde},
                       {"minADE_independent", m.min_ade_independent}};
  return j;
}

int run_eval(const EvalCliOptions& cli) {
  if (int{!cli.predictions.empty()} + int{!cli.checkpoint.empty()} + int{!cli.baseline.empty()} != 1) {
    throw CommandError(
        "eval: give exactly one of --predictions FILE, --checkpoint F and --baseline constant-velocity");
  }
  std::vector<eval::Forecast> forecasts;
  std::string source;
  Coverage coverage;
  if (!cli.baseline.empty()) {
    if (cli.baseline != "constant-velocity") {
      throw CommandError("eval: --baseline: unknown baseline '" + cli.baseline +
                         "' (known: constant-velocity)");
    }
    auto index = av2::discover_dataset(cli.data);
    if (!index) throw CommandError(index.error());
    for (const auto& files : index->scenarios) {
      ++coverage.given;
      auto scenario = av2::load_scenario_file(files);
      if (!scenario) {
        if (cli.strict) throw CommandError(files.scenario_id + ": " + scenario.error() + " (--strict)");
        coverage.broken.push_back({files.scenario_id, scenario.error()});
        continue;
      }
      if (!scenario->has_future()) {
        if (cli.strict) throw CommandError(files.scenario_id + ": no ground truth (test split) (--strict)");
        ++coverage.without_truth;
        continue;
      }
      forecasts.push_back(predict::constant_velocity_forecast(*scenario));
    }
    source = "constant velocity (1 world)";
  } else if (!cli.predictions.empty()) {
    auto read = eval::read_forecasts_json(cli.predictions);
    if (!read) throw CommandError(read.error());
    forecasts = std::move(*read);
    source = cli.predictions;
    coverage.given = static_cast<int64_t>(forecasts.size());
  } else {
    predict::PredictOptions options;
    options.checkpoint = cli.checkpoint;
    options.data = cli.data;
    options.threads = cli.threads;
    options.device = cli.device;
    options.precision = cli.precision;
    options.num_worlds = cli.num_worlds;
    options.require_future = true;  // test-split scenes have nothing to be scored against
    auto assembly = predict::parse_worlds_choice(cli.worlds);
    if (!assembly) throw CommandError(assembly.error());
    options.worlds = *assembly;
    options.seed = cli.seed;
    auto result = predict::predict_dataset(options);
    if (!result) throw CommandError(result.error());
    forecasts = std::move(result->forecasts);
    source = cli.checkpoint + " (" + std::string(joint::to_string(result->worlds)) + ")";
    coverage.without_truth = result->without_future;
    if (cli.strict && coverage.without_truth > 0) {
      throw CommandError(cli.data + ": " + std::to_string(coverage.without_truth) +
                         " scenarios have no ground truth (test split) (--strict)");
    }
    for (const auto& skip : result->skipped) {
      if (cli.strict) throw CommandError(skip.what + ": " + skip.reason + " (--strict)");
      coverage.unpredicted.push_back({skip.what, skip.reason});
    }
    coverage.given = static_cast<int64_t>(forecasts.size()) + coverage.without_truth +
                     static_cast<int64_t>(coverage.unpredicted.size());
  }
  forecasts = with_ground_truth(std::move(forecasts), cli.data, cli.strict, &coverage);
  if (forecasts.empty()) {
    throw CommandError("eval: no scenario with ground truth to evaluate (" +
                       std::to_string(coverage.given) + " given, " +
                       std::to_string(coverage.without_truth) + " without ground truth, " +
                       std::to_string(coverage.broken.size() + coverage.unpredicted.size()) +
                       " skipped)");
  }
  auto result = eval::evaluate_forecasts(forecasts);
  if (!result) throw CommandError(result.error());
  const auto& m = result->aggregate;
  const int k = forecasts.front().num_worlds;
  std::printf("%s on %d scenarios, %d scored actors, K = %d\n", source.c_str(), m.num_scenarios,
              m.num_actors, k);
  std::printf("  multi-world   minSADE %7.3f  minSFDE %7.3f  actorMR %6.3f  actorCR %6.3f  "
              "brier-minSFDE %7.3f\n",
              m.min_sade, m.min_sfde, m.actor_mr, m.actor_cr, m.brier_min_sfde);
  std::printf("  single-agent  minADE  %7.3f  minFDE  %7.3f  MR      %6.3f                 "
              "brier-minFDE  %7.3f\n",
              m.min_ade, m.min_fde, m.miss_rate, m.brier_min_fde);
  // Scene consistency on the interaction scenes (those with an interaction_<id>.json label).
  auto index = av2::discover_dataset(cli.data);
  if (!index) throw CommandError(index.error());
  auto labels = eval::read_interaction_outcomes(*index);
  if (!labels) throw CommandError("eval: " + labels.error());
  auto consistency = eval::evaluate_consistency(forecasts, result->scenarios, *labels);
  if (!consistency) throw CommandError("eval: " + consistency.error());
  const auto& c = *consistency;
  if (c.num_scenarios > 0) {
    std::printf("  consistency   %d interaction scenes: contradictory worlds %.3f  best world "
                "follows the true outcome %.3f  some world does %.3f  both outcomes %.3f\n",
                c.num_scenarios, c.contradictory_world_share, c.best_world_true_rate,
                c.true_outcome_coverage, c.both_outcomes_share);
  }
  const int64_t left_out = coverage.without_truth +
                           static_cast<int64_t>(coverage.broken.size() + coverage.unpredicted.size());
  std::printf("  covers %d of %ld scenarios", m.num_scenarios, static_cast<long>(coverage.given));
  if (left_out > 0) {
    std::printf(" (left out: %ld without ground truth (test split), %zu with a broken scenario "
                "or ground truth, %zu not predicted; --strict fails instead)",
                static_cast<long>(coverage.without_truth), coverage.broken.size(),
                coverage.unpredicted.size());
  }
  std::printf("\n");
  for (const auto* list : {&coverage.broken, &coverage.unpredicted}) {
    for (const auto& skip : *list) {
      std::printf("  left out %s: %s\n", skip.scenario.c_str(), skip.reason.c_str());
    }
  }
  if (!cli.json_out.empty()) {
    nlohmann::ordered_json out;
    out["source"] = source;
    out["num_worlds"] = k;
    out["aggregate"] = to_json(m);
    out["consistency"] = {{"interaction_scenarios", c.num_scenarios},
                          {"worlds", c.num_worlds},
                          {"contradictory_world_share", c.contradictory_world_share},
                          {"best_world_true_outcome", c.best_world_true_rate},
                          {"true_outcome_coverage", c.true_outcome_coverage},
                          {"both_outcomes_share", c.both_outcomes_share}};
    nlohmann::ordered_json skipped = nlohmann::ordered_json::array();
    for (const auto* list : {&coverage.broken, &coverage.unpredicted}) {
      for (const auto& skip : *list) {
        skipped.push_back({{"scenario_id", skip.scenario}, {"reason", skip.reason}});
      }
    }
    out["coverage"] = {{"scenarios_given", coverage.given},
                       {"scenarios_evaluated", m.num_scenarios},
                       {"without_ground_truth", coverage.without_truth},
                       {"skipped", skipped}};
    nlohmann::ordered_json per = nlohmann::ordered_json::array();
    for (const auto& s : result->scenarios) {
      nlohmann::ordered_json e;
      e["scenario_id"] = s.scenario_id;
      if (s.multi) {
        e["minSADE"] = s.multi->min_sade;
        e["minSFDE"] = s.multi->min_sfde;
        e["actorMR"] = s.multi->actor_mr;
        e["actorCR"] = s.multi->actor_cr;
        e["best_world"] = s.multi->best_world + 1;  // worlds count from 1, as in the figures
      }
      if (s.single) {
        e["minADE"] = s.single->min_ade;
        e["minFDE"] = s.single->min_fde;
        e["MR"] = s.single->miss;
      }
      per.push_back(std::move(e));
    }
    out["scenarios"] = std::move(per);
    if (Status status = write_file_atomic(cli.json_out, out.dump(2) + "\n"); !status) {
      throw CommandError(status.message());
    }
  }
  return 0;
}

}  // namespace

Command add_eval_command(CLI::App& root) {
  auto o = std::make_shared<EvalCliOptions>();
  CLI::App* app = root.add_subcommand("eval", "AV2 multi-world and single-agent metrics");
  app->add_option("--predictions", o->predictions, "forecast JSON (jointpred predict)");
  app->add_option("--checkpoint", o->checkpoint, "predict with this checkpoint first");
  app->add_option("--data", o->data, "AV2 data with futures (ground truth)")->required();
  app->add_option("--json", o->json_out, "write the metrics as JSON here");
  app->add_option("--baseline", o->baseline,
                  "score a baseline instead of a model: constant-velocity (each scored actor "
                  "extrapolated from its last observed state, one world)");
  app->add_option("--worlds", o->worlds,
                  "with --checkpoint: auto (the model's training), recombine, naive or scene");
  app->add_option("--seed", o->seed, "with --checkpoint: latent sampling seed (CVAE)");
  app->add_option("--num-worlds", o->num_worlds, "with --checkpoint: K")->check(CLI::Range(1, 64));
  app->add_option("--threads", o->threads, "torch + OpenBLAS threads (default 1; 0: all cores)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--device", o->device, "cpu, cuda or cuda:N");
  app->add_option("--precision", o->precision,
                  "with --checkpoint: fp32, or bf16 (the CPU kernels' GEMMs on bfloat16 inputs)")
      ->check(CLI::IsMember({"fp32", "bf16"}));
  app->add_flag("--strict", o->strict,
                "fail on a scenario without ground truth or with a broken one, instead of "
                "leaving it out and counting it");
  return {app, [o] { return run_eval(*o); }};
}

}  // namespace jp::cli
