// `jointpred predict --checkpoint F --data DIR --out FILE [--worlds auto|recombine|naive|scene]
// [--submission multi|single [--submission-out F.parquet]] [--with-gt]`: forecasts of the scored
// actors of every scenario in the city frame, K worlds, as JSON (eval/forecast_json.h), and
// optionally the AV2 challenge submission Parquet (av2/submission.h).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "jp/av2/submission.h"
#include "jp/cli/command.h"
#include "jp/core/log.h"
#include "jp/eval/forecast_json.h"
#include "jp/predict/predict_dataset.h"

namespace jp::cli {

namespace {

struct PredictCliOptions {
  std::string checkpoint;
  std::string data;
  std::string out;
  std::string worlds = "auto";
  int num_worlds = 6;
  uint64_t seed = 0;
  bool with_gt = false;
  std::string submission;      // "", multi, single
  std::string submission_out;  // default: <out>.parquet beside the JSON
  std::string device = "cpu";
  int threads = 1;
  std::string precision = "fp32";
  int64_t batch_size = 16;
};

int run_predict(const PredictCliOptions& cli) {
  predict::PredictOptions options;
  options.checkpoint = cli.checkpoint;
  options.data = cli.data;
  options.device = cli.device;
  options.threads = cli.threads;
  options.precision = cli.precision;
  options.batch_size = cli.batch_size;
  options.num_worlds = cli.num_worlds;
  options.with_gt = cli.with_gt;
  auto assembly = predict::parse_worlds_choice(cli.worlds);
  if (!assembly) throw CommandError(assembly.error());
  options.worlds = *assembly;
  options.seed = cli.seed;
  auto result = predict::predict_dataset(options);
  if (!result) throw CommandError(result.error());
  if (result->forecasts.empty()) throw CommandError(cli.data + ": no scenario could be predicted");
  if (Status status = eval::write_forecasts_json(cli.out, result->forecasts); !status) {
    throw CommandError(status.message());
  }
  std::printf("predicted %zu scenarios (%zu skipped) with %s, %d worlds (%s) -> %s\n",
              result->forecasts.size(), result->skipped.size(), result->model_description.c_str(),
              cli.num_worlds, std::string(joint::to_string(result->worlds)).c_str(), cli.out.c_str());
  std::printf("time: load+preprocess %.2f s, forward %.2f s, world assembly %.3f s\n",
              result->load_seconds, result->forward_seconds, result->assemble_seconds);
  if (!cli.submission.empty()) {
    std::vector<av2::ScenarioSubmission> rows;
    for (const auto& f : result->forecasts) {
      rows.push_back({f.scenario_id, f.track_ids, f.probs, f.pred_W});
    }
    std::filesystem::path path = cli.submission_out;
    if (path.empty()) path = std::filesystem::path(cli.out).replace_extension(".parquet");
    const auto kind = cli.submission == "single" ? av2::SubmissionKind::kSingleAgent
                                                 : av2::SubmissionKind::kMultiWorld;
    auto stats = av2::write_submission(path, rows, kind);
    if (!stats) throw CommandError(stats.error());
    std::printf("submission (%s): %ld scenarios, %ld rows -> %s\n", cli.submission.c_str(),
                static_cast<long>(stats->num_scenarios), static_cast<long>(stats->num_rows),
                path.c_str());
  }
  for (const auto& s : result->skipped) std::printf("  skipped %s: %s\n", s.what.c_str(), s.reason.c_str());
  return 0;
}

}  // namespace

Command add_predict_command(CLI::App& root) {
  auto o = std::make_shared<PredictCliOptions>();
  CLI::App* app = root.add_subcommand("predict", "predict K joint worlds for every scenario");
  app->add_option("--checkpoint", o->checkpoint, "jointpred or SIMPL checkpoint")->required();
  app->add_option("--data", o->data, "AV2 tree, split, scenario folder or file")->required();
  app->add_option("--out", o->out, "forecast JSON file")->required();
  app->add_option("--worlds", o->worlds,
                  "auto (the model's training: recombine for marginal, scene for joint models), "
                  "recombine (beam search over marginal modes), naive or scene");
  app->add_option("--seed", o->seed, "latent sampling seed of generative models (CVAE)");
  app->add_option("--num-worlds", o->num_worlds, "K")->check(CLI::Range(1, 64));
  app->add_flag("--with-gt", o->with_gt, "include the ground truth where the future exists");
  app->add_option("--submission", o->submission, "also write the AV2 submission: multi or single")
      ->check(CLI::IsMember({"multi", "single"}));
  app->add_option("--submission-out", o->submission_out, "submission Parquet (default: --out with .parquet)");
  app->add_option("--device", o->device, "cpu, cuda or cuda:N");
  app->add_option("--threads", o->threads, "torch + OpenBLAS threads (default 1; 0: all cores)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--batch-size", o->batch_size, "scenes per forward pass")->check(CLI::PositiveNumber);
  app->add_option("--precision", o->precision,
                  "fp32, or bf16: the CPU kernels' GEMMs on bfloat16 inputs (AVX512-BF16 CPUs; "
                  "faster, outputs move by bfloat16's rounding)")
      ->check(CLI::IsMember({"fp32", "bf16"}));
  return {app, [o] { return run_predict(*o); }};
}

}  // namespace jp::cli
