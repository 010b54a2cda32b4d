// `jointpred parquet-meta FILE`: prints a Parquet file's metadata, schema, column chunks and
// page headers (format in io/metadata_format.h).
#include <cstdio>
#include <string>

#include "jp/cli/command.h"
#include "jp/io/metadata_format.h"
#include "jp/io/parquet_reader.h"

namespace jp::cli {

Command add_parquet_meta_command(CLI::App& root) {
  auto file_name = std::make_shared<std::string>();
  Command command;
  command.app =
      root.add_subcommand("parquet-meta", "Print Parquet schema, row groups, codecs, encodings");
  command.app->add_option("file", *file_name, "Parquet file")->required();
  command.run = [file_name] {
    Expected<io::ParquetFile> file = io::ParquetFile::open(*file_name);
    if (!file) throw CommandError(file.error());
    Expected<std::string> text = io::format_metadata(*file);
    if (!text) throw CommandError(text.error());
    std::fwrite(text->data(), 1, text->size(), stdout);
    if (std::fflush(stdout) != 0) throw CommandError("cannot write to stdout");
    return 0;
  };
  return command;
}

}  // namespace jp::cli
