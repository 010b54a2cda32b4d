#include "jp/cli/command.h"
namespace jp::cli {
Command add_inspect_command(CLI::App& root) {
  Command command;
  command.app = root.add_subcommand("inspect", "Summarise AV2 scenarios");
  command.run = [] { return 0; };
  return command;
}
}  // namespace jp::cli
