// libFuzzer target for the Parquet reader: any input must either fail with an Expected error
// or open, after which every column decodes or fails cleanly, page headers list, the metadata
// describes itself and decoded cells format as CSV. A crash, sanitizer report, leak, huge
// allocation (-malloc_limit_mb) or hang is a bug.
//
// With JP_FUZZ_WRITE_SEEDS=<dir> set, start-up first writes a few small files made by our
// writer into <dir> (scripts/fuzz uses them as seeds, next to the real AV2 files if present).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "jp/io/csv_format.h"
#include "jp/io/metadata_format.h"
#include "jp/io/parquet_reader.h"
#include "jp/io/parquet_writer.h"

namespace {

// Small files covering every column kind, dictionary on and off, several row groups and
// pages, and the codecs the reader supports.
void write_seeds(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  int index = 0;
  for (const jp::io::Codec codec : {jp::io::Codec::kUncompressed, jp::io::Codec::kSnappy,
                                    jp::io::Codec::kGzip, jp::io::Codec::kZstd}) {
    for (const bool dictionary : {false, true}) {
      jp::io::WriterOptions options;
      options.codec = codec;
      options.dictionary = dictionary;
      options.row_group_size = 7;
      options.data_page_size = 64;
      jp::io::ParquetWriter writer(options);
      std::vector<uint8_t> bools;
      std::vector<int32_t> int32s;
      std::vector<int64_t> int64s;
      std::vector<double> doubles;
      std::vector<std::string> strings;
      std::vector<std::vector<double>> lists;
      for (int row = 0; row < 20; ++row) {
        bools.push_back(row % 3 == 0);
        int32s.push_back(row * 7 - 50);
        int64s.push_back(int64_t{row} << 33);
        doubles.push_back(row * 0.25 - 1);
        strings.push_back("track_" + std::to_string(row % 4));
        lists.push_back(std::vector<double>(static_cast<size_t>(row % 4), row * 1.5));
      }
      writer.add_bool_column("observed", bools);
      writer.add_int32_column("small", int32s);
      writer.add_int64_column("timestep", int64s);
      writer.add_double_column("position_x", doubles);
      writer.add_string_column("track_id", strings);
      writer.add_double_list_column("points", lists);
      const auto status = writer.write(dir / ("seed_" + std::to_string(index++) + ".parquet"));
      if (!status) std::abort();
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = std::getenv("JP_FUZZ_WRITE_SEEDS"); dir != nullptr && *dir != '\0') {
    write_seeds(dir);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto file = jp::io::ParquetFile::from_bytes(std::vector<uint8_t>(data, data + size), "fuzz");
  if (!file) return 0;
  const int columns = static_cast<int>(file->columns().size());
  for (int c = 0; c < columns; ++c) {
    auto column = file->read_column(c);
    if (!column) continue;
    // Touch the decoded structure the way consumers do: rows, offsets, validity, cells.
    std::string cell;
    const int64_t rows = std::min<int64_t>(column->num_rows(), 64);
    for (int64_t row = 0; row < rows; ++row) {
      cell.clear();
      jp::io::append_csv_cell(*column, row, &cell);
    }
    for (int group = 0; group < static_cast<int>(file->metadata().row_groups.size()); ++group) {
      (void)file->page_infos(group, c);
    }
  }
  (void)jp::io::format_metadata(*file);
  return 0;
}
