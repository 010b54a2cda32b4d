// Scenario loading: golden facts (av2-spec.md §1.5), every cell against the golden CSV
// dumps, validation errors, and the writer round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "jp/av2/scenario.h"
#include "jp/av2/scenario_summary.h"
#include "jp/io/parquet_reader.h"
#include "jp/io/parquet_writer.h"
#include "support/shared_dir.h"

namespace jp::av2 {
namespace {

namespace fs = std::filesystem;

fs::path shared_scenario(const std::string& id) {
  return *jp::testing::shared_dir() / "data" / "av2" / id / ("scenario_" + id + ".parquet");
}

const std::string kReferenceId = "0a1e6f0a-1817-4a98-b02e-db8c9327d151";

TEST(ScenarioGolden, ReferenceScenarioFacts) {
  JP_REQUIRE_SHARED();
  auto loaded = Scenario::load(shared_scenario(kReferenceId));
  ASSERT_TRUE(loaded) << loaded.error();
  const Scenario& s = *loaded;
  EXPECT_EQ(s.num_rows, 2434);
  EXPECT_EQ(s.tracks.size(), 58u);
  EXPECT_EQ(s.scenario_id, kReferenceId);
  EXPECT_EQ(s.focal_track_id, "138951");
  EXPECT_EQ(s.city, "austin");
  ASSERT_TRUE(s.map_id.has_value());
  EXPECT_EQ(*s.map_id, 74806u);
  ASSERT_TRUE(s.slice_id.has_value());
  EXPECT_EQ(*s.slice_id, "7bef7e1f-8c90-4ba5-b39e-b3f134aa5bbe");
  EXPECT_EQ(s.num_timestamps, 110);
  EXPECT_EQ(s.start_timestamp_ns, 315986559459579008.0);
  EXPECT_EQ(s.end_timestamp_ns, 315986570359579008.0);
  const auto ts = s.timestamps_ns();
  ASSERT_EQ(ts.size(), 110u);
  EXPECT_NEAR(ts[1] - ts[0], 1e8, 64.0);
  EXPECT_EQ(ts.back(), s.end_timestamp_ns);

  const Track& focal = s.focal_track();
  EXPECT_EQ(focal.object_type, ObjectType::kVehicle);
  EXPECT_EQ(focal.category, TrackCategory::kFocalTrack);
  EXPECT_EQ(focal.states.size(), 110u);
  const ObjectState* now = focal.state_at(49);
  ASSERT_NE(now, nullptr);
  EXPECT_EQ(now->x_W, -421.92191158089918);
  EXPECT_EQ(now->y_W, 1445.48246131829);
  EXPECT_EQ(now->heading_W, 1.4896016019530021);
  EXPECT_EQ(now->vx_W, 0.14990454299723557);
  EXPECT_EQ(now->vy_W, 1.8460643405343407);
  EXPECT_EQ(focal.state_at(109)->x_W, -421.86923102097796);
  EXPECT_EQ(focal.state_at(109)->y_W, 1447.3671346615292);

  const Track* scored = s.find_track("139344");
  ASSERT_NE(scored, nullptr);
  EXPECT_EQ(scored->category, TrackCategory::kScoredTrack);
  EXPECT_EQ(scored->states.size(), 110u);
  for (const char* id : {"139208", "139400", "139417", "139509", "AV"}) {
    const Track* track = s.find_track(id);
    ASSERT_NE(track, nullptr) << id;
    EXPECT_EQ(track->category, TrackCategory::kUnscoredTrack) << id;
    EXPECT_EQ(track->states.size(), 110u) << id;
  }

  const auto summary = summarize(s, StaticMap());
  const auto rows = [&](ObjectType t) { return summary.rows_by_object_type[static_cast<int>(t)]; };
  const auto tracks = [&](ObjectType t) {
    return summary.tracks_by_object_type[static_cast<int>(t)];
  };
  EXPECT_EQ(rows(ObjectType::kVehicle), 1774);
  EXPECT_EQ(rows(ObjectType::kPedestrian), 329);
  EXPECT_EQ(rows(ObjectType::kStatic), 167);
  EXPECT_EQ(rows(ObjectType::kRiderlessBicycle), 142);
  EXPECT_EQ(rows(ObjectType::kBackground), 22);
  EXPECT_EQ(tracks(ObjectType::kVehicle), 32);
  EXPECT_EQ(tracks(ObjectType::kPedestrian), 12);
  EXPECT_EQ(tracks(ObjectType::kStatic), 8);
  EXPECT_EQ(tracks(ObjectType::kRiderlessBicycle), 4);
  EXPECT_EQ(tracks(ObjectType::kBackground), 2);
  EXPECT_EQ(summary.rows_by_category, (std::array<int64_t, 4>{1664, 550, 110, 110}));
  EXPECT_EQ(summary.tracks_by_category, (std::array<int64_t, 4>{51, 5, 1, 1}));
  EXPECT_EQ(summary.num_observed_rows, 1130);
  EXPECT_EQ(summary.num_future_rows, 1304);
  EXPECT_EQ(summary.tracks_at_current_step, 25);
  EXPECT_EQ(summary.scored_track_ids, (std::vector<std::string>{"138951", "139344"}));
  EXPECT_TRUE(summary.has_future);

  int full_tracks = 0, future_only = 0;
  size_t min_len = 1000, max_len = 0;
  int64_t timestep_sum = 0;
  double x_min = 1e300, x_max = -1e300;
  for (const Track& track : s.tracks) {
    if (track.states.size() == 110) ++full_tracks;
    if (track.states.front().timestep >= 50) ++future_only;
    min_len = std::min(min_len, track.states.size());
    max_len = std::max(max_len, track.states.size());
    for (const auto& state : track.states) {
      timestep_sum += state.timestep;
      x_min = std::min(x_min, state.x_W);
      x_max = std::max(x_max, state.x_W);
      EXPECT_EQ(state.observed, state.timestep < 50);
    }
  }
  EXPECT_EQ(full_tracks, 7);
  EXPECT_EQ(future_only, 20);
  EXPECT_EQ(min_len, 10u);
  EXPECT_EQ(max_len, 110u);
  EXPECT_EQ(timestep_sum, 131005);
  EXPECT_EQ(x_min, -459.1988930389972);
  EXPECT_EQ(x_max, -317.54783597416514);
}

TEST(ScenarioGolden, DatasetEncodedFacts) {
  JP_REQUIRE_SHARED();
  {
    auto s = Scenario::load(shared_scenario("194e339a-c8d2-4a0c-bfad-650994edbb2a"));
    ASSERT_TRUE(s) << s.error();
    EXPECT_EQ(s->num_rows, 2554);
    EXPECT_EQ(s->tracks.size(), 42u);
    EXPECT_EQ(s->focal_track_id, "48706");
    EXPECT_FALSE(s->map_id.has_value());
    EXPECT_FALSE(s->slice_id.has_value());
    const auto summary = summarize(*s, StaticMap());
    EXPECT_EQ(summary.tracks_by_category, (std::array<int64_t, 4>{27, 5, 9, 1}));
    EXPECT_EQ(summary.rows_by_category, (std::array<int64_t, 4>{904, 550, 990, 110}));
    EXPECT_EQ(summary.scored_track_ids.size(), 10u);
    EXPECT_EQ(summary.scored_track_ids.front(), "48706");
    EXPECT_EQ(s->find_track("48785")->object_type, ObjectType::kStatic);
    EXPECT_EQ(summary.num_observed_rows, 1169);
    EXPECT_EQ(summary.num_future_rows, 1385);
    EXPECT_EQ(summary.max_timestep, 109);
  }
  {
    auto s = Scenario::load(shared_scenario("0a0af725-fbc3-41de-b969-3be718f694e2"));
    ASSERT_TRUE(s) << s.error();
    EXPECT_EQ(s->num_rows, 569);
    EXPECT_EQ(s->tracks.size(), 19u);
    EXPECT_EQ(s->focal_track_id, "9024");
    EXPECT_FALSE(s->has_future());
    const auto summary = summarize(*s, StaticMap());
    EXPECT_EQ(summary.tracks_by_category, (std::array<int64_t, 4>{14, 4, 0, 1}));
    EXPECT_EQ(summary.rows_by_category, (std::array<int64_t, 4>{319, 200, 0, 50}));
    EXPECT_EQ(summary.scored_track_ids, (std::vector<std::string>{"9024"}));
    EXPECT_EQ(summary.max_timestep, 49);
    EXPECT_EQ(s->num_timestamps, 110);
  }
}

// Every state of every shared scenario equals the golden CSV row (bit-exact doubles).
TEST(ScenarioGolden, EveryRowMatchesGoldenCsv) {
  JP_REQUIRE_SHARED();
  for (const auto& dir : jp::testing::shared_scenario_dirs()) {
    const std::string id = dir.filename().string();
    SCOPED_TRACE(id);
    auto s = Scenario::load(dir / ("scenario_" + id + ".parquet"));
    ASSERT_TRUE(s) << s.error();
    std::ifstream csv(*jp::testing::shared_dir() / "golden" / "parquet" / ("scenario_" + id + ".csv"));
    ASSERT_TRUE(csv.good());
    std::string line;
    std::getline(csv, line);
    std::map<std::string, int> col;
    {
      std::stringstream header(line);
      std::string name;
      for (int i = 0; std::getline(header, name, ','); ++i) col[name] = i;
    }
    int64_t rows = 0;
    while (std::getline(csv, line)) {
      std::vector<std::string> cells;
      std::stringstream row(line);
      std::string cell;
      while (std::getline(row, cell, ',')) cells.push_back(cell);
      const Track* track = s->find_track(cells[col["track_id"]]);
      ASSERT_NE(track, nullptr);
      EXPECT_EQ(to_string(track->object_type), cells[col["object_type"]]);
      EXPECT_EQ(static_cast<int>(track->category), std::stoi(cells[col["object_category"]]));
      const ObjectState* state = track->state_at(std::stoi(cells[col["timestep"]]));
      ASSERT_NE(state, nullptr);
      EXPECT_EQ(state->observed, cells[col["observed"]] == "true");
      EXPECT_EQ(state->x_W, std::strtod(cells[col["position_x"]].c_str(), nullptr));
      EXPECT_EQ(state->y_W, std::strtod(cells[col["position_y"]].c_str(), nullptr));
      EXPECT_EQ(state->heading_W, std::strtod(cells[col["heading"]].c_str(), nullptr));
      EXPECT_EQ(state->vx_W, std::strtod(cells[col["velocity_x"]].c_str(), nullptr));
      EXPECT_EQ(state->vy_W, std::strtod(cells[col["velocity_y"]].c_str(), nullptr));
      EXPECT_EQ(s->city, cells[col["city"]]);
      EXPECT_EQ(s->focal_track_id, cells[col["focal_track_id"]]);
      ++rows;
    }
    EXPECT_EQ(rows, s->num_rows);
  }
}

// ---- validation on hand-made files -------------------------------------------------------

// A small valid scenario: a focal track and the AV over all 110 steps.
Scenario make_scenario() {
  Scenario s;
  s.scenario_id = "00000000-0000-4000-8000-000000000001";
  s.city = "austin";
  s.focal_track_id = "42";
  s.start_timestamp_ns = 1e17;
  s.end_timestamp_ns = 1e17 + 109 * 1e8;
  for (const char* id : {"42", "AV"}) {
    Track track;
    track.track_id = id;
    track.object_type = ObjectType::kVehicle;
    track.category = std::string(id) == "42" ? TrackCategory::kFocalTrack
                                              : TrackCategory::kUnscoredTrack;
    for (int t = 0; t < 110; ++t) {
      ObjectState state;
      state.timestep = t;
      state.observed = t < 50;
      state.x_W = 100.0 + t * 0.5 + (id[0] == 'A' ? 10 : 0);
      state.y_W = -200.0;
      state.vx_W = 5.0;
      track.states.push_back(state);
    }
    s.tracks.push_back(track);
  }
  s.num_rows = 220;
  return s;
}

TEST(ScenarioWriter, RoundTripIsExact) {
  const auto dir = jp::testing::make_temp_dir("jp-scenario");
  Scenario s = make_scenario();
  s.tracks[0].states[7].heading_W = 3.141592653589793;
  s.tracks[1].states.erase(s.tracks[1].states.begin(), s.tracks[1].states.begin() + 30);
  s.num_rows = 190;
  s.map_id = 123456789;
  s.slice_id = "slice";
  const auto path = dir / "scenario_x.parquet";
  ASSERT_TRUE(write_scenario(s, path)) << "write failed";
  auto back = Scenario::load(path);
  ASSERT_TRUE(back) << back.error();
  EXPECT_EQ(back->scenario_id, s.scenario_id);
  EXPECT_EQ(back->num_rows, s.num_rows);
  EXPECT_EQ(back->map_id, s.map_id);
  EXPECT_EQ(back->slice_id, s.slice_id);
  ASSERT_EQ(back->tracks.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    ASSERT_EQ(back->tracks[i].states.size(), s.tracks[i].states.size());
    for (size_t j = 0; j < s.tracks[i].states.size(); ++j) {
      const auto& a = back->tracks[i].states[j];
      const auto& b = s.tracks[i].states[j];
      EXPECT_EQ(a.timestep, b.timestep);
      EXPECT_EQ(a.x_W, b.x_W);
      EXPECT_EQ(a.heading_W, b.heading_W);
      EXPECT_EQ(a.observed, b.observed);
    }
  }
}

// Writes `s` and returns the load error (empty when it loaded).
std::string load_error_of(const Scenario& s, const std::string& name = "scenario_bad.parquet") {
  const auto dir = jp::testing::make_temp_dir("jp-scenario-bad");
  const auto path = dir / name;
  const Status written = write_scenario(s, path);
  if (!written) return "write: " + written.message();
  auto loaded = Scenario::load(path);
  if (loaded) return "";
  EXPECT_NE(loaded.error().find(path.string()), std::string::npos)
      << "error does not name the file: " << loaded.error();
  EXPECT_EQ(loaded.error().find('\n'), std::string::npos) << "error is not one line";
  return loaded.error();
}

TEST(ScenarioValidation, DuplicateTimestep) {
  Scenario s = make_scenario();
  s.tracks[1].states[5].timestep = 4;
  EXPECT_NE(load_error_of(s).find("duplicate rows for track AV at timestep 4"), std::string::npos);
}

TEST(ScenarioValidation, TimestepOutOfRange) {
  Scenario s = make_scenario();
  s.tracks[1].states.back().timestep = 110;
  EXPECT_NE(load_error_of(s).find("timestep 110 outside 0..109"), std::string::npos);
  s = make_scenario();
  s.tracks[1].states.front().timestep = -1;
  EXPECT_NE(load_error_of(s).find("timestep -1 outside"), std::string::npos);
}

TEST(ScenarioValidation, NoFocalTrack) {
  Scenario s = make_scenario();
  s.focal_track_id = "77";
  EXPECT_NE(load_error_of(s).find("focal"), std::string::npos);
  s = make_scenario();
  s.tracks[0].category = TrackCategory::kScoredTrack;
  EXPECT_NE(load_error_of(s).find("focal track 42 has category 2"), std::string::npos);
}

TEST(ScenarioValidation, NonFiniteValues) {
  Scenario s = make_scenario();
  s.tracks[0].states[3].y_W = std::nan("");
  EXPECT_NE(load_error_of(s).find("non-finite"), std::string::npos);
  s = make_scenario();
  s.tracks[1].states[3].vx_W = INFINITY;
  EXPECT_NE(load_error_of(s).find("non-finite"), std::string::npos);
}

// Builds a parquet with the given columns directly (to break types and per-track constancy).
std::string load_error_of_columns(const std::function<void(io::ParquetWriter&, int)>& add) {
  const auto dir = jp::testing::make_temp_dir("jp-scenario-cols");
  const auto path = dir / "scenario_cols.parquet";
  io::ParquetWriter writer;
  add(writer, 4);
  const Status written = writer.write(path);
  if (!written) return "write: " + written.message();
  auto loaded = Scenario::load(path);
  if (loaded) return "";
  EXPECT_NE(loaded.error().find(path.string()), std::string::npos) << loaded.error();
  return loaded.error();
}

// All 16 columns for 4 rows: focal "1" at t=0,1 and "AV" at t=0,1. `skip` names a column to
// leave out; the overrides replace one column.
void add_columns(io::ParquetWriter& w, int n, const std::string& skip = "",
                 const std::string& category_override = "") {
  const auto strings = [n](const std::string& v) { return std::vector<std::string>(n, v); };
  const auto doubles = [n](double v) { return std::vector<double>(n, v); };
  if (skip != "observed") w.add_bool_column("observed", std::vector<uint8_t>(n, 1));
  if (skip != "track_id") w.add_string_column("track_id", {"1", "1", "AV", "AV"});
  if (skip != "object_type") {
    w.add_string_column("object_type", {"vehicle", category_override == "type" ? "bus" : "vehicle",
                                        "vehicle", "vehicle"});
  }
  if (skip != "object_category") {
    w.add_int64_column("object_category", {3, category_override == "category" ? 2 : 3, 1, 1});
  }
  if (skip != "timestep") w.add_int64_column("timestep", {0, 1, 0, 1});
  for (const char* name : {"position_x", "position_y", "heading", "velocity_x", "velocity_y"}) {
    if (skip != name) w.add_double_column(name, doubles(1.0));
  }
  if (skip != "scenario_id") w.add_string_column("scenario_id", strings("cols"));
  if (skip != "start_timestamp") w.add_double_column("start_timestamp", doubles(0));
  if (skip != "end_timestamp") w.add_double_column("end_timestamp", doubles(1.09e10));
  if (skip != "num_timestamps") {
    if (category_override == "num_timestamps_type") {
      w.add_double_column("num_timestamps", doubles(110));
    } else {
      w.add_int64_column("num_timestamps", std::vector<int64_t>(n, 110));
    }
  }
  if (skip != "focal_track_id") w.add_string_column("focal_track_id", strings("1"));
  if (skip != "city") w.add_string_column("city", strings("austin"));
}

TEST(ScenarioValidation, ValidColumnsLoad) {
  EXPECT_EQ(load_error_of_columns([](io::ParquetWriter& w, int n) { add_columns(w, n); }), "");
}

TEST(ScenarioValidation, MissingColumn) {
  for (const char* name : {"observed", "track_id", "timestep", "heading", "city"}) {
    const auto error = load_error_of_columns(
        [name](io::ParquetWriter& w, int n) { add_columns(w, n, name); });
    EXPECT_NE(error.find(std::string("missing column '") + name + "'"), std::string::npos)
        << error;
  }
}

TEST(ScenarioValidation, MistypedColumn) {
  const auto error = load_error_of_columns(
      [](io::ParquetWriter& w, int n) { add_columns(w, n, "", "num_timestamps_type"); });
  EXPECT_NE(error.find("column 'num_timestamps' has type DOUBLE, expected INT64"),
            std::string::npos)
      << error;
}

TEST(ScenarioValidation, InconsistentTypeOrCategory) {
  auto error = load_error_of_columns(
      [](io::ParquetWriter& w, int n) { add_columns(w, n, "", "type"); });
  EXPECT_NE(error.find("track 1 has inconsistent object_type"), std::string::npos) << error;
  error = load_error_of_columns(
      [](io::ParquetWriter& w, int n) { add_columns(w, n, "", "category"); });
  EXPECT_NE(error.find("track 1 has inconsistent object_category"), std::string::npos) << error;
}

TEST(ScenarioValidation, MissingFileNamesIt) {
  auto loaded = Scenario::load("no/such/scenario_x.parquet");
  ASSERT_FALSE(loaded);
  EXPECT_NE(loaded.error().find("no/such/scenario_x.parquet"), std::string::npos);
}

// Truncated and byte-flipped real files: every case is an error naming the file or a valid
// scenario (a flipped mantissa bit is still a readable number) — never a crash.
TEST(ScenarioRobustness, TruncatedAndFlippedRealFiles) {
  JP_REQUIRE_SHARED();
  const auto dir = jp::testing::make_temp_dir("jp-scenario-fuzz");
  int errors = 0, loaded_ok = 0;
  for (const auto& scenario_dir : jp::testing::shared_scenario_dirs()) {
    const std::string id = scenario_dir.filename().string();
    std::ifstream in(scenario_dir / ("scenario_" + id + ".parquet"), std::ios::binary);
    const std::string original((std::istreambuf_iterator<char>(in)), {});
    const auto path = dir / ("scenario_" + id + ".parquet");
    const auto try_bytes = [&](const std::string& bytes) {
      std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
      auto loaded = Scenario::load(path);
      if (loaded) {
        ++loaded_ok;
      } else {
        ++errors;
        EXPECT_NE(loaded.error().find(path.string()), std::string::npos) << loaded.error();
      }
    };
    const size_t step = original.size() / 40 + 1;
    for (size_t cut = 0; cut < original.size(); cut += step) try_bytes(original.substr(0, cut));
    for (size_t cut = original.size() - 40; cut < original.size(); ++cut) {
      try_bytes(original.substr(0, cut));
    }
    uint64_t state = 12345;
    for (int flip = 0; flip < 60; ++flip) {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      std::string bytes = original;
      // Bias half of the flips into the footer, where metadata lives.
      const size_t footer_start = bytes.size() > 5000 ? bytes.size() - 5000 : 0;
      const size_t pos = (flip % 2 == 0) ? (state >> 33) % bytes.size()
                                         : footer_start + (state >> 33) % (bytes.size() - footer_start);
      bytes[pos] = static_cast<char>(bytes[pos] ^ (1 << ((state >> 20) % 8)));
      try_bytes(bytes);
    }
  }
  EXPECT_GT(errors, 0);
  std::printf("truncation/flip cases: %d errors, %d still loadable\n", errors, loaded_ok);
}

}  // namespace
}  // namespace jp::av2
