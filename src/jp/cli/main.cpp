// The `jointpred` binary: one subcommand per file under commands/. Errors are caught here
// once and become one line on stderr and a non-zero exit (architecture.md §2.8).
#include <cstdio>
#include <exception>
#include <vector>

#include "jp/cli/command.h"
#include "jp/core/check.h"
#include "jp/core/interrupt.h"
#include "jp/core/log.h"

namespace jp::cli {

CommandError run_error(const std::string& message) {
  const int signal = interrupt_signal();
  return CommandError(message, signal != 0 ? 128 + signal : 1);
}

}  // namespace jp::cli

int main(int argc, char** argv) {
  CLI::App root{"jointpred: scene-consistent (joint) motion prediction on Argoverse 2"};
  root.require_subcommand(1);
  // Parse errors are one line too, like every other error of the binary.
  root.failure_message([](const CLI::App*, const CLI::Error& e) {
    return "jointpred: " + std::string(e.what()) + " (see --help)\n";
  });
  root.set_version_flag("--version", "jointpred 0.1.0");
  std::string log_level = "info";
  root.add_option("--log-level", log_level, "debug, info, warn, error or off")
      ->check(CLI::IsMember({"debug", "info", "warn", "error", "off"}));

  std::vector<jp::cli::Command> commands = {
      jp::cli::add_inspect_command(root),
      jp::cli::add_parquet_cat_command(root),
      jp::cli::add_parquet_meta_command(root),
      jp::cli::add_synth_command(root),
      jp::cli::add_demo_command(root),
      jp::cli::add_launch_command(root),
#ifdef JP_WITH_RENDER
      jp::cli::add_render_command(root),
      jp::cli::add_plot_run_command(root),
#endif
#ifdef JP_WITH_TORCH
      jp::cli::add_preprocess_command(root),
      jp::cli::add_train_command(root),
      jp::cli::add_predict_command(root),
      jp::cli::add_eval_command(root),
      jp::cli::add_experiment_command(root),
      jp::cli::add_export_command(root),
#endif
  };

  try {
    root.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return root.exit(e);
  }
  jp::log::Level level = jp::log::Level::kInfo;
  jp::log::parse_level(log_level, &level);
  jp::log::set_level(level);

  try {
    for (const auto& command : commands) {
      if (command.app->parsed()) return command.run();
    }
    std::fprintf(stderr, "jointpred: no subcommand given (see --help)\n");
    return 2;
  } catch (const jp::cli::CommandError& e) {
    std::fprintf(stderr, "jointpred: %s\n", e.what());
    return e.exit_code();
  } catch (const jp::ContractError& e) {
    std::fprintf(stderr, "jointpred: internal error: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "jointpred: %s\n", e.what());
    return 1;
  }
}
