// One subcommand of the `jointpred` binary: its CLI11 app and what to run once parsed.
// Flags are parsed only here in cli/ and copied into typed options before any library call.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <stdexcept>
#include <string>

namespace jp::cli {

struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;  // returns the process exit code
};

// Thrown by a command for a data-driven failure; main prints "jointpred: <message>" and exits
// with `exit_code` (1; 128 + signal for a run stopped by SIGINT / SIGTERM).
class CommandError : public std::runtime_error {
 public:
  explicit CommandError(const std::string& message, int exit_code = 1)
      : std::runtime_error(message), exit_code_(exit_code) {}
  int exit_code() const { return exit_code_; }

 private:
  int exit_code_ = 1;
};

// The error of a failed long-running step: with a pending SIGINT / SIGTERM
// (core/interrupt.h) the exit code is 128 + the signal, else 1.
CommandError run_error(const std::string& message);

// Each commands/<name>.cpp defines one of these.
Command add_inspect_command(CLI::App& root);
Command add_parquet_cat_command(CLI::App& root);
Command add_parquet_meta_command(CLI::App& root);
Command add_synth_command(CLI::App& root);
Command add_demo_command(CLI::App& root);
Command add_launch_command(CLI::App& root);
Command add_preprocess_command(CLI::App& root);  // only with JP_WITH_TORCH
Command add_train_command(CLI::App& root);       // only with JP_WITH_TORCH
Command add_predict_command(CLI::App& root);     // only with JP_WITH_TORCH
Command add_eval_command(CLI::App& root);        // only with JP_WITH_TORCH
Command add_experiment_command(CLI::App& root);  // only with JP_WITH_TORCH
Command add_export_command(CLI::App& root);      // only with JP_WITH_TORCH
Command add_render_command(CLI::App& root);      // only with JP_WITH_RENDER
Command add_plot_run_command(CLI::App& root);    // only with JP_WITH_RENDER

}  // namespace jp::cli
