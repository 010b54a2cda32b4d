// The paper's experiment (`jointpred experiment`): train (or load) each model, evaluate it on the
// validation split with the AV2 multi-world metrics (Table I), measure its inference time per
// scene and fit T = g0 + ga N_a + gl N_l (Table II), and write both tables as Markdown and JSON.
//
// Model names are configurations: by default the six paper models of configs/paper/ embedded in
// the binary (train/embedded_configs.h; found from any folder), or `<config_dir>/<name>.yaml` (a
// folder on disk, or an embedded one such as study, configs/study/);
// an overlay (a file, or an embedded name) and --set overrides apply on top of
// each. The results folder is locked (one experiment writes it at a time). Runs live in <out>/runs/<name>; a finished run is
// loaded instead of retrained, an unfinished one resumed (its stored configuration must equal the
// requested one). Evaluation uses each run's last checkpoint (the validation split also selects
// best.ckpt, so scoring best.ckpt on it would be optimistic). Table I starts with a
// constant-velocity reference row on the same scenarios.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "jp/core/status.h"
#include "jp/eval/forecast.h"
#include "jp/eval/metrics.h"
#include "jp/eval/timing_fit.h"

namespace jp::experiment {

struct PaperModel {
  const char* name;          // configuration name
  const char* row;           // Table I/II row label
  const char* mean_row;      // generative: the row of variant b (prior mean first); else null
  const char* timing_row;    // Table II row label
};
// The six models of the paper, in table order.
extern const std::vector<PaperModel> kPaperModels;

struct ExperimentOptions {
  std::vector<std::string> models;      // configuration names
  std::filesystem::path data;           // AV2 tree (or cache root) with train/ and val/
  std::filesystem::path out;            // results folder
  std::filesystem::path config_dir;      // empty: the embedded configs/paper/
  std::filesystem::path overlay;        // optional YAML applied on top of every model's config
  std::vector<std::string> overrides;   // key=value, after the overlay
  int threads = 1;                      // torch + OpenBLAS threads; 0: all cores
  std::string device = "cpu";           // training, evaluation and timing: cpu | cuda | cuda:N
  int num_worlds = 6;                   // K
  int sample_repeats = 3;               // generative models: evaluations with seeds 0..n-1
  int64_t max_timing_scenes = 0;        // scenes timed per model; 0: every validation scene
  int timing_repeats = 3;               // timed runs per scene (the median counts)
  // Warm starts: every model listed after this one starts from the weights of its last.ckpt
  // (init.checkpoint, init.partial: the tensors whose name and shape match). Empty: none.
  std::string warm_start_from;
  // Trains this model a second time with run.seed + 1 (runs/<name>_seed2) and adds its row, so
  // that the tables show how much a result moves with the seed. Empty: none.
  std::string second_seed_model;
  // Non-empty: every model's multi-world AV2 submission for the test split (data/test) in this
  // folder, ready to upload (Table I as the paper made it, on the test server): <model>.parquet,
  // for a generative model <model>_<a|b>_seed<s>.parquet for variants a and b and sampling
  // seeds 0..sample_repeats-1.
  std::filesystem::path submissions;
};

// A metric over repeated evaluations (one value for deterministic models: std 0).
struct Stat {
  double mean = 0, std = 0;
  int count = 0;
};

struct TableOneRow {
  std::string model;  // configuration name
  std::string row;    // label
  bool generative = false;
  Stat min_sfde, min_sade, actor_mr, actor_cr;  // multi-world, K worlds
  Stat min_fde, min_ade, miss_rate;             // single-agent (focal), for reference
  int num_scenarios = 0;
  // Scene consistency on the labelled interaction scenes (eval/consistency.h); 0 scenes: none.
  Stat contradictory, best_world_true, both_outcomes;
  int interaction_scenarios = 0;
  // Mean over scenes of eval::world_spread: how far the K worlds are apart (m); near 0 for a
  // generative model whose samples collapsed onto one world.
  Stat world_spread;
};

struct TableTwoRow {
  std::string model;
  std::string row;
  eval::TimingFit fit;  // ms
};

struct ModelRun {
  std::string model;
  std::filesystem::path run_dir;
  std::string status;  // "trained", "resumed", "loaded"
  int64_t epochs = 0;
  double train_seconds = 0;
  double final_train_loss = 0;
};

// The worlds of one model on the figure scene (the first evaluation: seed 0, variant a).
struct FigureForecast {
  std::string model;  // run name
  std::string row;    // Table I label
  eval::Forecast forecast;
};

struct SubmissionFile {
  std::string model;    // run name
  std::string variant;  // "", "a" or "b"
  int seed = 0;
  std::filesystem::path file;
  int64_t scenarios = 0, rows = 0;
};

struct ExperimentResult {
  std::string device_name;  // what trained, evaluated and timed (models::device_name)
  std::vector<ModelRun> runs;
  // One labelled interaction scene of the validation split (any scene when none is labelled),
  // the same for every model: the one whose worlds are furthest apart (eval::world_spread) in the
  // first model's predictions. The CLI draws each model's worlds on it (render builds).
  std::string figure_scenario_id;
  std::vector<FigureForecast> figures;
  std::vector<TableOneRow> table_one;
  std::vector<TableTwoRow> table_two;
  std::vector<SubmissionFile> submissions;
  std::filesystem::path markdown;  // <out>/tables.md
  std::filesystem::path json;      // <out>/results.json
};

Expected<ExperimentResult> run_experiment(const ExperimentOptions& options);

// The two tables as Markdown (same rows and columns as the paper's Tables I and II).
std::string tables_markdown(const ExperimentResult& result, int num_worlds);

}  // namespace jp::experiment
