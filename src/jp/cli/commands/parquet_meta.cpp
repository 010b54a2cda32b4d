#include "jp/cli/command.h"
namespace jp::cli {
Command add_parquet_meta_command(CLI::App& root) {
  Command command;
  command.app = root.add_subcommand("parquet-meta", "Print Parquet schema, row groups, codecs, encodings");
  command.run = [] { return 0; };
  return command;
}
}  // namespace jp::cli
