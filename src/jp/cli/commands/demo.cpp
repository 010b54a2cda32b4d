#include "jp/cli/command.h"
namespace jp::cli {
Command add_demo_command(CLI::App& root) {
  Command command;
  command.app = root.add_subcommand("demo", "demo");
  command.run = [] { return 0; };
  return command;
}
}  // namespace jp::cli
