// `jointpred parquet-cat FILE [--columns a,b]`: prints a Parquet file as CSV on stdout
// (formatting conventions in io/csv_format.h).
#include <cstdio>
#include <string>
#include <vector>

#include "jp/cli/command.h"
#include "jp/io/csv_format.h"
#include "jp/io/parquet_reader.h"

namespace jp::cli {

namespace {
struct ParquetCatOptions {
  std::string file;
  std::vector<std::string> columns;  // empty: all, in file order
};
}  // namespace

Command add_parquet_cat_command(CLI::App& root) {
  auto options = std::make_shared<ParquetCatOptions>();
  Command command;
  command.app = root.add_subcommand("parquet-cat", "Print a Parquet file as CSV");
  command.app->add_option("file", options->file, "Parquet file")->required();
  command.app
      ->add_option("--columns", options->columns,
                   "Comma-separated columns to print, in this order (default: all)")
      ->delimiter(',');
  command.run = [options] {
    Expected<io::ParquetFile> file = io::ParquetFile::open(options->file);
    if (!file) throw CommandError(file.error());
    Status status = io::write_csv(*file, options->columns, [](std::string_view text) {
      std::fwrite(text.data(), 1, text.size(), stdout);
    });
    if (!status) throw CommandError(status.message());
    if (std::fflush(stdout) != 0) throw CommandError("cannot write to stdout");
    return 0;
  };
  return command;
}

}  // namespace jp::cli
