#include "jp/cli/command.h"
namespace jp::cli {
Command add_parquet_cat_command(CLI::App& root) {
  Command command;
  command.app = root.add_subcommand("parquet-cat", "Print a Parquet file as CSV");
  command.run = [] { return 0; };
  return command;
}
}  // namespace jp::cli
