#include "jp/cli/command.h"
namespace jp::cli {
Command add_synth_command(CLI::App& root) {
  Command command;
  command.app = root.add_subcommand("synth", "synth");
  command.run = [] { return 0; };
  return command;
}
}  // namespace jp::cli
