// I/O benchmarks.
//
// Parquet: BM_ParquetDecodeScenario decodes every column of one real AV2 scenario file (from
// ../shared/data/av2, or JP_SHARED_DIR) held in memory, one benchmark per file;
// BM_ParquetDecodeAllScenarios decodes all of them per iteration (time per scenario = time /
// items); BM_ParquetWriteRoundTrip writes a scenario-sized table (2500 rows, 16 columns) and
// decodes it again. Target: scenario + map load at 500/s overall, so a scenario's Parquet
// decode must stay well under 1 ms on one core.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "jp/core/file_util.h"
#include "jp/io/parquet_reader.h"
#include "jp/io/parquet_writer.h"

#ifndef JP_SOURCE_DIR
#error "JP_SOURCE_DIR must be defined by the build"
#endif

namespace {

struct ScenarioFile {
  std::string name;
  std::shared_ptr<const std::vector<uint8_t>> bytes;
};

std::filesystem::path shared_dir() {
  if (const char* env = std::getenv("JP_SHARED_DIR"); env != nullptr && *env != '\0') return env;
  return std::filesystem::path(JP_SOURCE_DIR).parent_path() / "shared";
}

const std::vector<ScenarioFile>& scenario_files() {
  static const std::vector<ScenarioFile> files = [] {
    std::vector<ScenarioFile> result;
    std::error_code ec;
    const std::filesystem::path root = shared_dir() / "data" / "av2";
    if (!std::filesystem::is_directory(root, ec)) return result;
    std::vector<std::filesystem::path> dirs;
    for (const auto& entry : std::filesystem::directory_iterator(root, ec)) {
      if (entry.is_directory()) dirs.push_back(entry.path());
    }
    std::sort(dirs.begin(), dirs.end());
    for (const auto& dir : dirs) {
      const std::string name = "scenario_" + dir.filename().string() + ".parquet";
      jp::Expected<std::vector<uint8_t>> bytes = jp::read_file_bytes(dir / name);
      if (!bytes) continue;
      result.push_back(
          {name, std::make_shared<const std::vector<uint8_t>>(std::move(bytes).value())});
    }
    return result;
  }();
  return files;
}

// Decodes every column; false (with the error reported) on failure.
bool decode_all(const ScenarioFile& scenario, benchmark::State& state, int64_t* rows) {
  jp::Expected<jp::io::ParquetFile> file =
      jp::io::ParquetFile::from_bytes(scenario.bytes, scenario.name);
  if (!file) {
    state.SkipWithError(file.error().c_str());
    return false;
  }
  for (size_t c = 0; c < file->columns().size(); ++c) {
    jp::Expected<jp::io::Column> column = file->read_column(static_cast<int>(c));
    if (!column) {
      state.SkipWithError(column.error().c_str());
      return false;
    }
    benchmark::DoNotOptimize(column->num_slots());
  }
  *rows += file->num_rows();
  return true;
}

void BM_ParquetDecodeScenario(benchmark::State& state) {
  const auto& files = scenario_files();
  if (files.empty()) {
    state.SkipWithError("no scenario files (set JP_SHARED_DIR)");
    return;
  }
  const ScenarioFile& scenario = files[static_cast<size_t>(state.range(0)) % files.size()];
  int64_t rows = 0;
  for (auto _ : state) {
    if (!decode_all(scenario, state, &rows)) break;
  }
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(scenario.bytes->size()));
  state.counters["rows/s"] =
      benchmark::Counter(static_cast<double>(rows), benchmark::Counter::kIsRate);
  state.SetLabel(scenario.name.substr(9, 8) + " " + std::to_string(scenario.bytes->size() / 1024) +
                 " KiB");
}
BENCHMARK(BM_ParquetDecodeScenario)->Apply([](benchmark::internal::Benchmark* bench) {
  const size_t count = std::max<size_t>(1, scenario_files().size());
  for (size_t i = 0; i < count; ++i) bench->Arg(static_cast<int64_t>(i));
});

void BM_ParquetDecodeAllScenarios(benchmark::State& state) {
  const auto& files = scenario_files();
  if (files.empty()) {
    state.SkipWithError("no scenario files (set JP_SHARED_DIR)");
    return;
  }
  int64_t rows = 0;
  for (auto _ : state) {
    for (const ScenarioFile& scenario : files) {
      if (!decode_all(scenario, state, &rows)) return;
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(files.size()));
}
BENCHMARK(BM_ParquetDecodeAllScenarios);

// A table shaped like an AV2 scenario: 2500 rows of 16 columns, ~40 tracks x 110 steps.
jp::io::ParquetWriter scenario_like_writer(bool dictionary) {
  jp::io::WriterOptions options;
  options.dictionary = dictionary;
  jp::io::ParquetWriter writer(options);
  const int rows = 2500;
  std::vector<uint8_t> observed;
  std::vector<std::string> track_id, object_type, scenario_id, focal, city;
  std::vector<int64_t> category, timestep, num_timestamps;
  std::vector<double> x, y, heading, vx, vy, start, end;
  for (int row = 0; row < rows; ++row) {
    const int track = row / 110;
    const int step = row % 110;
    observed.push_back(step < 50);
    track_id.push_back(std::to_string(48000 + track));
    object_type.push_back(track % 5 == 0 ? "pedestrian" : "vehicle");
    category.push_back(track % 4);
    timestep.push_back(step);
    x.push_back(60.0 + track * 3.1 + step * 0.173205080756887);
    y.push_back(-640.0 - track * 1.7 + step * 0.0141421356237);
    heading.push_back(-1.89 + step * 1e-3 + track * 0.01);
    vx.push_back(1.2281490496091083e-06 * step);
    vy.push_back(5.3224893616240076e-06 * track);
    scenario_id.push_back("194e339a-c8d2-4a0c-bfad-650994edbb2a");
    start.push_back(3.1597112345992998e+17);
    end.push_back(3.1597113435992998e+17);
    num_timestamps.push_back(110);
    focal.push_back("48706");
    city.push_back("austin");
  }
  writer.add_bool_column("observed", observed);
  writer.add_string_column("track_id", track_id);
  writer.add_string_column("object_type", object_type);
  writer.add_int64_column("object_category", category);
  writer.add_int64_column("timestep", timestep);
  writer.add_double_column("position_x", x);
  writer.add_double_column("position_y", y);
  writer.add_double_column("heading", heading);
  writer.add_double_column("velocity_x", vx);
  writer.add_double_column("velocity_y", vy);
  writer.add_string_column("scenario_id", scenario_id);
  writer.add_double_column("start_timestamp", start);
  writer.add_double_column("end_timestamp", end);
  writer.add_int64_column("num_timestamps", num_timestamps);
  writer.add_string_column("focal_track_id", focal);
  writer.add_string_column("city", city);
  return writer;
}

void BM_ParquetWriteRoundTrip(benchmark::State& state) {
  const jp::io::ParquetWriter writer = scenario_like_writer(state.range(0) != 0);
  int64_t bytes_written = 0;
  int64_t rows = 0;
  for (auto _ : state) {
    jp::Expected<std::vector<uint8_t>> bytes = writer.to_bytes();
    if (!bytes) {
      state.SkipWithError(bytes.error().c_str());
      break;
    }
    bytes_written += static_cast<int64_t>(bytes->size());
    const ScenarioFile file{"round_trip.parquet",
                            std::make_shared<const std::vector<uint8_t>>(std::move(bytes).value())};
    if (!decode_all(file, state, &rows)) break;
  }
  state.SetBytesProcessed(bytes_written);
  state.SetLabel(state.range(0) != 0 ? "dictionary+snappy" : "plain+snappy");
}
BENCHMARK(BM_ParquetWriteRoundTrip)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
