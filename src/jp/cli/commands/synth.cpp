// `jointpred synth --out DIR --scenarios N --seed S [--preset default|interaction] [--splits ...]
// [--layouts ...] [--threads N]`:
// writes a synthetic data set in the AV2 layout (train/<id>/scenario_<id>.parquet and
// log_map_archive_<id>.json, val/, test/ without future rows). The same seed gives the same
// bytes whatever the thread count. Ends with one summary line on stdout.
#include <charconv>
#include <cstdio>
#include <memory>
#include <string>

#include "jp/cli/command.h"
#include "jp/synth/dataset_writer.h"

namespace jp::cli {

namespace {

// A whole number in [lo, hi] from option text; one error line otherwise.
int64_t parse_count_option(const char* name, const std::string& text, int64_t lo, int64_t hi) {
  int64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || value < lo || value > hi) {
    throw CommandError(std::string("synth: ") + name + ": expected a whole number in [" +
                       std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + text + "'");
  }
  return value;
}

uint64_t parse_seed_option(const std::string& text) {
  uint64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) {
    throw CommandError("synth: --seed: expected a non-negative 64-bit integer, got '" + text + "'");
  }
  return value;
}

// Numbers are taken as text and parsed here so that a bad value gives one error line.
struct SynthOptions {
  std::string out;
  std::string scenarios = "100";
  std::string seed = "1";
  std::string splits = "train=0.8,val=0.1,test=0.1";
  std::string preset = "default";
  std::string layouts;  // empty: the preset's layouts
  std::string threads = "1";
  bool quiet = false;
};

int run_synth(const SynthOptions& options) {
  if (options.out.empty()) throw CommandError("synth: --out DIR is required");
  synth::DatasetConfig config;
  config.out_dir = options.out;
  config.num_scenarios = parse_count_option("--scenarios", options.scenarios, 1, 10'000'000);
  const uint64_t seed = parse_seed_option(options.seed);
  auto generator = synth::preset_config(options.preset, seed);
  if (!generator) throw CommandError("synth: " + generator.error());
  config.generator = std::move(*generator);
  config.threads = static_cast<int>(parse_count_option("--threads", options.threads, 1, 256));
  config.show_progress = !options.quiet;
  auto splits = synth::parse_split_fractions(options.splits);
  if (!splits) throw CommandError(splits.error());
  config.splits = *splits;
  if (!options.layouts.empty()) {
    auto layouts = synth::parse_layout_list(options.layouts);
    if (!layouts) throw CommandError(layouts.error());
    config.generator.layouts = std::move(*layouts);
  }
  if (Status status = config.validate(); !status) throw CommandError("synth: " + status.message());

  const auto summary = synth::write_dataset(config);
  if (!summary) throw CommandError(summary.error());
  std::printf("%s\n", synth::describe(config, *summary).c_str());
  return 0;
}

}  // namespace

Command add_synth_command(CLI::App& root) {
  auto options = std::make_shared<SynthOptions>();
  Command command;
  command.app = root.add_subcommand(
      "synth", "Write a synthetic AV2-format data set (road layouts with interacting traffic)");
  command.app->add_option("--out", options->out,
                          "output folder (created; scenario folders of the same ids are replaced)");
  command.app->add_option("--scenarios", options->scenarios, "number of scenarios over all splits")
      ->capture_default_str();
  command.app->add_option("--seed", options->seed, "base seed (same seed, same bytes)")
      ->capture_default_str();
  command.app->add_option("--splits", options->splits, "shares of the splits, summing to 1")
      ->capture_default_str();
  command.app
      ->add_option("--preset", options->preset,
                   "default (every layout) or interaction (interaction benchmark: intersection, "
                   "t_junction; interaction_<id>.json labels in train/ and val/)")
      ->capture_default_str();
  command.app->add_option("--layouts", options->layouts,
                          "road layouts to draw from: intersection, t_junction, merge, straight "
                          "(default: the preset's)");
  command.app
      ->add_option("--threads", options->threads,
                   "generation threads (output does not depend on it)")
      ->capture_default_str();
  command.app->add_flag("--quiet", options->quiet, "no progress output");
  command.run = [options] { return run_synth(*options); };
  return command;
}

}  // namespace jp::cli
