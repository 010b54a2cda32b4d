// Writes a Scenario as an AV2 scenario parquet (the dataset files' 16 columns, plus map_id and
// slice_id when the scenario has them), one row per (track, timestep).
#include "jp/av2/scenario.h"
#include "jp/io/parquet_writer.h"

namespace jp::av2 {

Status write_scenario(const Scenario& scenario, const std::filesystem::path& path) {
  int64_t num_rows = 0;
  for (const Track& track : scenario.tracks) num_rows += static_cast<int64_t>(track.states.size());
  if (num_rows == 0) return Status::error(path.string() + ": scenario has no rows to write");

  std::vector<uint8_t> observed;
  std::vector<std::string> track_id, object_type;
  std::vector<int64_t> object_category, timestep;
  std::vector<double> position_x, position_y, heading, velocity_x, velocity_y;
  observed.reserve(num_rows);
  track_id.reserve(num_rows);
  object_type.reserve(num_rows);
  object_category.reserve(num_rows);
  timestep.reserve(num_rows);
  for (auto* column : {&position_x, &position_y, &heading, &velocity_x, &velocity_y}) {
    column->reserve(num_rows);
  }
  for (const Track& track : scenario.tracks) {
    for (const ObjectState& state : track.states) {
      observed.push_back(state.observed ? 1 : 0);
      track_id.push_back(track.track_id);
      object_type.emplace_back(to_string(track.object_type));
      object_category.push_back(static_cast<int64_t>(track.category));
      timestep.push_back(state.timestep);
      position_x.push_back(state.x_W);
      position_y.push_back(state.y_W);
      heading.push_back(state.heading_W);
      velocity_x.push_back(state.vx_W);
      velocity_y.push_back(state.vy_W);
    }
  }

  // Like pyarrow 7, which wrote the dataset files: SNAPPY pages, dictionary encoding.
  io::WriterOptions options;
  options.codec = io::Codec::kSnappy;
  options.dictionary = true;
  options.created_by = "jointpred synthetic AV2 writer";
  io::ParquetWriter writer(options);
  const auto repeat_string = [num_rows](const std::string& value) {
    return std::vector<std::string>(static_cast<size_t>(num_rows), value);
  };
  const auto repeat_double = [num_rows](double value) {
    return std::vector<double>(static_cast<size_t>(num_rows), value);
  };
  writer.add_bool_column("observed", std::move(observed));
  writer.add_string_column("track_id", std::move(track_id));
  writer.add_string_column("object_type", std::move(object_type));
  writer.add_int64_column("object_category", std::move(object_category));
  writer.add_int64_column("timestep", std::move(timestep));
  writer.add_double_column("position_x", std::move(position_x));
  writer.add_double_column("position_y", std::move(position_y));
  writer.add_double_column("heading", std::move(heading));
  writer.add_double_column("velocity_x", std::move(velocity_x));
  writer.add_double_column("velocity_y", std::move(velocity_y));
  writer.add_string_column("scenario_id", repeat_string(scenario.scenario_id));
  writer.add_double_column("start_timestamp", repeat_double(scenario.start_timestamp_ns));
  writer.add_double_column("end_timestamp", repeat_double(scenario.end_timestamp_ns));
  writer.add_int64_column("num_timestamps",
                          std::vector<int64_t>(static_cast<size_t>(num_rows),
                                               scenario.num_timestamps));
  writer.add_string_column("focal_track_id", repeat_string(scenario.focal_track_id));
  writer.add_string_column("city", repeat_string(scenario.city));
  if (scenario.map_id) {
    writer.add_int64_column("map_id", std::vector<int64_t>(static_cast<size_t>(num_rows),
                                                           static_cast<int64_t>(*scenario.map_id)));
  }
  if (scenario.slice_id) writer.add_string_column("slice_id", repeat_string(*scenario.slice_id));
  return writer.write(path);
}

}  // namespace jp::av2
