// One AV2 motion-forecasting scenario (`scenario_<id>.parquet`, av2-spec.md §1).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "jp/av2/types.h"
#include "jp/core/status.h"

namespace jp::av2 {

// The state of a track at one timestep, city frame.
struct ObjectState {
  bool observed = false;   // the file's `observed` flag (timestep < 50)
  int timestep = 0;        // 0..109
  double x_W = 0.0;        // bounding-box centre, m
  double y_W = 0.0;
  double heading_W = 0.0;  // rad, counter-clockwise from +x
  double vx_W = 0.0;       // m/s
  double vy_W = 0.0;
};

struct Track {
  std::string track_id;
  ObjectType object_type = ObjectType::kUnknown;
  TrackCategory category = TrackCategory::kTrackFragment;
  std::vector<ObjectState> states;  // sorted by timestep, unique timesteps

  // The state at `timestep`, or nullptr when the track was not observed then.
  const ObjectState* state_at(int timestep) const;
  bool has_state_at(int timestep) const { return state_at(timestep) != nullptr; }
};

struct Scenario {
  std::string scenario_id;
  std::string city;
  std::string focal_track_id;
  std::optional<uint64_t> map_id;       // only in some files
  std::optional<std::string> slice_id;
  double start_timestamp_ns = 0.0;      // stored as float64 in the files
  double end_timestamp_ns = 0.0;
  int num_timestamps = kNumTimesteps;
  std::vector<Track> tracks;            // file order (grouped by track_id)
  int64_t num_rows = 0;

  // Rebuilt timestamps: linspace(start, end, num_timestamps).
  std::vector<double> timestamps_ns() const;
  const Track* find_track(std::string_view track_id) const;
  const Track& focal_track() const;
  // Tracks of category 2 or 3, focal first, then file order (the multi-world scored actors).
  std::vector<const Track*> scored_tracks() const;
  // True when any track has a state at a future timestep (train/val); false for the test split.
  bool has_future() const;

  // Loads and validates a scenario parquet (missing or mistyped columns, timesteps outside
  // 0..109, duplicate (track, timestep), inconsistent per-track type/category, no focal track,
  // non-finite values: each an error naming the file and the cause).
  static Expected<Scenario> load(const std::filesystem::path& path);
};

// Writes a scenario in the AV2 dataset layout (16 columns, or 18 when map_id/slice_id are
// set), one row per (track, timestep) in track then timestep order.
Status write_scenario(const Scenario& scenario, const std::filesystem::path& path);

}  // namespace jp::av2
