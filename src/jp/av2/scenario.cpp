#include "jp/av2/scenario.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <string_view>
#include <unordered_map>

#include "jp/io/parquet_reader.h"

namespace jp::av2 {

namespace {

// A short form of a value for messages: 4312.5, 1e+80.
std::string bound_text(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", v);
  return buffer;
}

// Which physical bound of av2/types.h a state breaks; empty when none.
std::string out_of_bounds(const ObjectState& s) {
  if (std::abs(s.x_W) > kMaxAbsCoordinate_m || std::abs(s.y_W) > kMaxAbsCoordinate_m) {
    return "position (" + bound_text(s.x_W) + ", " + bound_text(s.y_W) +
           ") out of bounds (|x|, |y| <= 1e9 m)";
  }
  const double speed = std::hypot(s.vx_W, s.vy_W);
  if (speed > kMaxSpeed_mps) {
    return "velocity (" + bound_text(s.vx_W) + ", " + bound_text(s.vy_W) + ") m/s out of bounds "
           "(speed <= 343 m/s)";
  }
  if (std::abs(s.heading_W) > kMaxAbsHeading_rad) {
    return "heading " + bound_text(s.heading_W) + " rad out of bounds (|heading| <= 2 pi)";
  }
  return "";
}


using io::Column;
using io::ParquetFile;
using io::PhysicalType;

// The scenario columns the loader needs (av2-spec.md §1.2), by name and physical type.
struct ColumnSpec {
  std::string_view name;
  PhysicalType type;
  bool required;
};

constexpr ColumnSpec kObserved{"observed", PhysicalType::kBoolean, true};
constexpr ColumnSpec kTrackId{"track_id", PhysicalType::kByteArray, true};
constexpr ColumnSpec kObjectType{"object_type", PhysicalType::kByteArray, true};
constexpr ColumnSpec kObjectCategory{"object_category", PhysicalType::kInt64, true};
constexpr ColumnSpec kTimestep{"timestep", PhysicalType::kInt64, true};
constexpr ColumnSpec kPositionX{"position_x", PhysicalType::kDouble, true};
constexpr ColumnSpec kPositionY{"position_y", PhysicalType::kDouble, true};
constexpr ColumnSpec kHeading{"heading", PhysicalType::kDouble, true};
constexpr ColumnSpec kVelocityX{"velocity_x", PhysicalType::kDouble, true};
constexpr ColumnSpec kVelocityY{"velocity_y", PhysicalType::kDouble, true};
constexpr ColumnSpec kScenarioId{"scenario_id", PhysicalType::kByteArray, true};
constexpr ColumnSpec kStartTimestamp{"start_timestamp", PhysicalType::kDouble, true};
constexpr ColumnSpec kEndTimestamp{"end_timestamp", PhysicalType::kDouble, true};
constexpr ColumnSpec kNumTimestamps{"num_timestamps", PhysicalType::kInt64, true};
constexpr ColumnSpec kFocalTrackId{"focal_track_id", PhysicalType::kByteArray, true};
constexpr ColumnSpec kCity{"city", PhysicalType::kByteArray, true};
constexpr ColumnSpec kMapId{"map_id", PhysicalType::kInt64, false};
constexpr ColumnSpec kSliceId{"slice_id", PhysicalType::kByteArray, false};

// Reads one column and checks its type, flatness and absence of nulls. A missing optional
// column gives an empty optional.
Expected<std::optional<Column>> read_checked(const ParquetFile& file, const ColumnSpec& spec) {
  const int index = file.find_column(spec.name);
  if (index < 0) {
    if (!spec.required) return std::optional<Column>();
    return Error{"missing column '" + std::string(spec.name) + "'"};
  }
  const auto& descriptor = file.columns()[index];
  if (descriptor.type != spec.type || descriptor.is_list) {
    return Error{"column '" + std::string(spec.name) + "' has type " +
                 std::string(io::to_string(descriptor.type)) + (descriptor.is_list ? " list" : "") +
                 ", expected " + std::string(io::to_string(spec.type))};
  }
  JP_ASSIGN_OR_RETURN(Column column, file.read_column(index));
  if (column.num_slots() != file.num_rows()) {
    return Error{"column '" + std::string(spec.name) + "' has " +
                 std::to_string(column.num_slots()) + " values for " +
                 std::to_string(file.num_rows()) + " rows"};
  }
  if (const int64_t nulls = column.null_count(); nulls > 0) {
    return Error{"column '" + std::string(spec.name) + "' has " + std::to_string(nulls) +
                 " null values"};
  }
  return std::optional<Column>(std::move(column));
}

Expected<Column> read_required(const ParquetFile& file, const ColumnSpec& spec) {
  JP_ASSIGN_OR_RETURN(std::optional<Column> column, read_checked(file, spec));
  return std::move(*column);
}

std::string row_text(int64_t row) { return "row " + std::to_string(row); }

// Scenario-level values are repeated on every row; they must agree with row 0.
template <typename Get>
Status check_constant(const Column& column, int64_t num_rows, Get get) {
  const auto first = get(column, 0);
  for (int64_t row = 1; row < num_rows; ++row) {
    if (get(column, row) != first) {
      return Status::error("column '" + column.name() + "' is not constant (" + row_text(row) +
                           " differs from row 0)");
    }
  }
  return Status::ok();
}

Expected<Scenario> load_from_file(const ParquetFile& file) {
  const int64_t num_rows = file.num_rows();
  if (num_rows <= 0) return Error{"no rows"};

  JP_ASSIGN_OR_RETURN(Column observed, read_required(file, kObserved));
  JP_ASSIGN_OR_RETURN(Column track_id, read_required(file, kTrackId));
  JP_ASSIGN_OR_RETURN(Column object_type, read_required(file, kObjectType));
  JP_ASSIGN_OR_RETURN(Column object_category, read_required(file, kObjectCategory));
  JP_ASSIGN_OR_RETURN(Column timestep, read_required(file, kTimestep));
  JP_ASSIGN_OR_RETURN(Column position_x, read_required(file, kPositionX));
  JP_ASSIGN_OR_RETURN(Column position_y, read_required(file, kPositionY));
  JP_ASSIGN_OR_RETURN(Column heading, read_required(file, kHeading));
  JP_ASSIGN_OR_RETURN(Column velocity_x, read_required(file, kVelocityX));
  JP_ASSIGN_OR_RETURN(Column velocity_y, read_required(file, kVelocityY));
  JP_ASSIGN_OR_RETURN(Column scenario_id, read_required(file, kScenarioId));
  JP_ASSIGN_OR_RETURN(Column start_timestamp, read_required(file, kStartTimestamp));
  JP_ASSIGN_OR_RETURN(Column end_timestamp, read_required(file, kEndTimestamp));
  JP_ASSIGN_OR_RETURN(Column num_timestamps, read_required(file, kNumTimestamps));
  JP_ASSIGN_OR_RETURN(Column focal_track_id, read_required(file, kFocalTrackId));
  JP_ASSIGN_OR_RETURN(Column city, read_required(file, kCity));
  JP_ASSIGN_OR_RETURN(std::optional<Column> map_id, read_checked(file, kMapId));
  JP_ASSIGN_OR_RETURN(std::optional<Column> slice_id, read_checked(file, kSliceId));

  const auto get_bytes = [](const Column& c, int64_t row) { return c.bytes(row); };
  const auto get_double = [](const Column& c, int64_t row) {
    // Compare bit patterns so that equal NaNs do not count as "different"; finiteness is
    // checked separately.
    return std::bit_cast<uint64_t>(c.doubles()[row]);
  };
  const auto get_int64 = [](const Column& c, int64_t row) { return c.int64s()[row]; };
  JP_RETURN_IF_ERROR(check_constant(scenario_id, num_rows, get_bytes));
  JP_RETURN_IF_ERROR(check_constant(focal_track_id, num_rows, get_bytes));
  JP_RETURN_IF_ERROR(check_constant(city, num_rows, get_bytes));
  JP_RETURN_IF_ERROR(check_constant(start_timestamp, num_rows, get_double));
  JP_RETURN_IF_ERROR(check_constant(end_timestamp, num_rows, get_double));
  JP_RETURN_IF_ERROR(check_constant(num_timestamps, num_rows, get_int64));
  if (map_id) JP_RETURN_IF_ERROR(check_constant(*map_id, num_rows, get_int64));
  if (slice_id) JP_RETURN_IF_ERROR(check_constant(*slice_id, num_rows, get_bytes));

  Scenario scenario;
  scenario.num_rows = num_rows;
  scenario.scenario_id = std::string(scenario_id.bytes(0));
  scenario.focal_track_id = std::string(focal_track_id.bytes(0));
  scenario.city = std::string(city.bytes(0));
  scenario.start_timestamp_ns = start_timestamp.doubles()[0];
  scenario.end_timestamp_ns = end_timestamp.doubles()[0];
  if (!std::isfinite(scenario.start_timestamp_ns) || !std::isfinite(scenario.end_timestamp_ns)) {
    return Error{"non-finite start_timestamp or end_timestamp"};
  }
  if (num_timestamps.int64s()[0] != kNumTimesteps) {
    return Error{"num_timestamps is " + std::to_string(num_timestamps.int64s()[0]) +
                 ", expected " + std::to_string(kNumTimesteps)};
  }
  scenario.num_timestamps = kNumTimesteps;
  if (map_id) scenario.map_id = static_cast<uint64_t>(map_id->int64s()[0]);
  if (slice_id) scenario.slice_id = std::string(slice_id->bytes(0));
  if (scenario.scenario_id.empty()) return Error{"empty scenario_id"};
  if (scenario.focal_track_id.empty()) return Error{"empty focal_track_id"};

  // Group rows by track id (rows of a track are contiguous in real files, but nothing relies
  // on it).
  std::unordered_map<std::string_view, size_t> track_index;
  track_index.reserve(128);
  std::vector<Track>& tracks = scenario.tracks;
  const auto types = object_type;  // alias for readability below
  const auto xs = position_x.doubles();
  const auto ys = position_y.doubles();
  const auto hs = heading.doubles();
  const auto vxs = velocity_x.doubles();
  const auto vys = velocity_y.doubles();
  const auto ts = timestep.int64s();
  const auto categories = object_category.int64s();
  const auto observed_flags = observed.bools();
  std::string_view previous_type_text;
  ObjectType previous_type = ObjectType::kUnknown;
  for (int64_t row = 0; row < num_rows; ++row) {
    const std::string_view id = track_id.bytes(row);
    if (id.empty()) return Error{row_text(row) + ": empty track_id"};
    const std::string_view type_text = types.bytes(row);
    ObjectType type;
    if (type_text == previous_type_text && row > 0) {
      type = previous_type;
    } else {
      const auto parsed = parse_object_type(type_text);
      if (!parsed) {
        return Error{row_text(row) + ": unknown object_type '" + std::string(type_text) + "'"};
      }
      type = *parsed;
      previous_type_text = type_text;
      previous_type = type;
    }
    const int64_t category = categories[row];
    if (category < 0 || category >= kNumTrackCategories) {
      return Error{row_text(row) + ": object_category " + std::to_string(category) +
                   " outside 0..3"};
    }
    const int64_t step = ts[row];
    if (step < 0 || step >= kNumTimesteps) {
      return Error{row_text(row) + ": timestep " + std::to_string(step) + " outside 0..109"};
    }
    ObjectState state;
    state.observed = observed_flags[row] != 0;
    state.timestep = static_cast<int>(step);
    state.x_W = xs[row];
    state.y_W = ys[row];
    state.heading_W = hs[row];
    state.vx_W = vxs[row];
    state.vy_W = vys[row];
    if (!std::isfinite(state.x_W) || !std::isfinite(state.y_W) ||
        !std::isfinite(state.heading_W) || !std::isfinite(state.vx_W) ||
        !std::isfinite(state.vy_W)) {
      return Error{row_text(row) + " (track " + std::string(id) + ", timestep " +
                   std::to_string(step) + "): non-finite position, heading or velocity"};
    }
    if (std::string bad = out_of_bounds(state); !bad.empty()) {
      return Error{row_text(row) + " (track " + std::string(id) + ", timestep " +
                   std::to_string(step) + "): " + bad};
    }

    auto [it, inserted] = track_index.try_emplace(id, tracks.size());
    if (inserted) {
      Track& track = tracks.emplace_back();
      track.track_id = std::string(id);
      track.object_type = type;
      track.category = static_cast<TrackCategory>(category);
      track.states.reserve(kNumTimesteps);
    }
    Track& track = tracks[it->second];
    if (track.object_type != type) {
      return Error{"track " + track.track_id + " has inconsistent object_type ('" +
                   std::string(to_string(track.object_type)) + "' and '" +
                   std::string(type_text) + "')"};
    }
    if (track.category != static_cast<TrackCategory>(category)) {
      return Error{"track " + track.track_id + " has inconsistent object_category (" +
                   std::to_string(static_cast<int>(track.category)) + " and " +
                   std::to_string(category) + ")"};
    }
    track.states.push_back(state);
  }

  for (Track& track : tracks) {
    auto& states = track.states;
    const auto by_step = [](const ObjectState& a, const ObjectState& b) {
      return a.timestep < b.timestep;
    };
    if (!std::is_sorted(states.begin(), states.end(), by_step)) {
      std::stable_sort(states.begin(), states.end(), by_step);
    }
    for (size_t i = 1; i < states.size(); ++i) {
      if (states[i].timestep == states[i - 1].timestep) {
        return Error{"duplicate rows for track " + track.track_id + " at timestep " +
                     std::to_string(states[i].timestep)};
      }
    }
    states.shrink_to_fit();
  }
  // The av2 loader groups with pandas groupby, which orders tracks by id; do the same so that
  // every consumer (SIMPL's actor order in particular) sees the reference order.
  std::sort(tracks.begin(), tracks.end(),
            [](const Track& a, const Track& b) { return a.track_id < b.track_id; });

  int focal_count = 0;
  for (const Track& track : tracks) {
    if (track.category == TrackCategory::kFocalTrack) {
      ++focal_count;
      if (track.track_id != scenario.focal_track_id) {
        return Error{"track " + track.track_id + " has category 3 (focal) but focal_track_id is " +
                     scenario.focal_track_id};
      }
    }
  }
  const Track* focal = scenario.find_track(scenario.focal_track_id);
  if (focal == nullptr) {
    return Error{"no focal track: focal_track_id " + scenario.focal_track_id +
                 " has no rows"};
  }
  if (focal->category != TrackCategory::kFocalTrack || focal_count != 1) {
    return Error{"focal track " + scenario.focal_track_id + " has category " +
                 std::to_string(static_cast<int>(focal->category)) + ", expected 3"};
  }
  // Every position within kMaxScenarioExtent_m of the focal track's current position (its first
  // one when it has none at the current step).
  const ObjectState* anchor = focal->state_at(kCurrentStep);
  if (anchor == nullptr) anchor = &focal->states.front();
  for (const Track& track : tracks) {
    for (const ObjectState& state : track.states) {
      const double distance = std::hypot(state.x_W - anchor->x_W, state.y_W - anchor->y_W);
      if (distance > kMaxScenarioExtent_m) {
        return Error{"track " + track.track_id + ", timestep " + std::to_string(state.timestep) +
                     ": position (" + bound_text(state.x_W) + ", " + bound_text(state.y_W) +
                     ") lies " + bound_text(distance) + " m from the focal track (more than " +
                     bound_text(kMaxScenarioExtent_m) + " m: a corrupt value)"};
      }
    }
  }
  return scenario;
}

}  // namespace

const ObjectState* Track::state_at(int timestep) const {
  if (states.empty()) return nullptr;
  // Fast path: no gaps between the first state and `timestep`.
  const int offset = timestep - states.front().timestep;
  if (offset >= 0 && offset < static_cast<int>(states.size()) &&
      states[offset].timestep == timestep) {
    return &states[offset];
  }
  const auto it = std::lower_bound(
      states.begin(), states.end(), timestep,
      [](const ObjectState& state, int step) { return state.timestep < step; });
  return (it != states.end() && it->timestep == timestep) ? &*it : nullptr;
}

std::vector<double> Scenario::timestamps_ns() const {
  std::vector<double> result(num_timestamps);
  if (num_timestamps == 1) {
    result[0] = start_timestamp_ns;
    return result;
  }
  // numpy.linspace: start + i * step, with the last value set to `end` exactly.
  const double step = (end_timestamp_ns - start_timestamp_ns) / (num_timestamps - 1);
  for (int i = 0; i < num_timestamps; ++i) result[i] = start_timestamp_ns + i * step;
  result.back() = end_timestamp_ns;
  return result;
}

const Track* Scenario::find_track(std::string_view track_id) const {
  for (const Track& track : tracks) {
    if (track.track_id == track_id) return &track;
  }
  return nullptr;
}

const Track& Scenario::focal_track() const {
  const Track* focal = find_track(focal_track_id);
  JP_CHECK(focal != nullptr, "scenario ", scenario_id, " has no focal track");
  return *focal;
}

std::vector<const Track*> Scenario::scored_tracks() const {
  std::vector<const Track*> result;
  result.push_back(&focal_track());
  for (const Track& track : tracks) {
    if (track.category == TrackCategory::kScoredTrack) result.push_back(&track);
  }
  return result;
}

bool Scenario::has_future() const {
  for (const Track& track : tracks) {
    if (!track.states.empty() && track.states.back().timestep >= kNumObservedSteps) return true;
  }
  return false;
}

Expected<Scenario> Scenario::load(const std::filesystem::path& path) {
  JP_ASSIGN_OR_RETURN(ParquetFile file, ParquetFile::open(path));
  auto scenario = load_from_file(file);
  // Reader errors already name the file; the loader's own errors get it prefixed.
  if (!scenario && !scenario.error().starts_with(file.name())) {
    return std::move(scenario).with_context(file.name());
  }
  return scenario;
}

}  // namespace jp::av2
