// `jointpred inspect PATH [--json]`: per scenario, city, focal track, tracks per object type
// and category, scored actors, observed/future steps and map element counts; for a data set,
// totals and the skipped scenarios with reasons.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "jp/av2/dataset.h"
#include "jp/av2/scenario_source.h"
#include "jp/av2/scenario_summary.h"
#include "jp/cli/command.h"
#include "jp/core/log.h"

namespace jp::cli {

namespace {

struct InspectOptions {
  std::string path;  // a data set tree, a scenario folder or a scenario parquet
  bool json = false;
};

nlohmann::ordered_json to_json(const av2::ScenarioSummary& s) {
  nlohmann::ordered_json rows_by_type = nlohmann::ordered_json::object();
  nlohmann::ordered_json tracks_by_type = nlohmann::ordered_json::object();
  for (int type = 0; type < av2::kNumObjectTypes; ++type) {
    if (s.tracks_by_object_type[type] == 0) continue;
    const std::string name(av2::to_string(static_cast<av2::ObjectType>(type)));
    rows_by_type[name] = s.rows_by_object_type[type];
    tracks_by_type[name] = s.tracks_by_object_type[type];
  }
  nlohmann::ordered_json tracks_by_category = nlohmann::ordered_json::object();
  nlohmann::ordered_json rows_by_category = nlohmann::ordered_json::object();
  for (int category = 0; category < av2::kNumTrackCategories; ++category) {
    tracks_by_category[std::to_string(category)] = s.tracks_by_category[category];
    rows_by_category[std::to_string(category)] = s.rows_by_category[category];
  }
  nlohmann::ordered_json out;
  out["scenario_id"] = s.scenario_id;
  out["city"] = s.city;
  out["focal_track_id"] = s.focal_track_id;
  out["num_tracks"] = s.num_tracks;
  out["num_rows"] = s.num_rows;
  out["rows_by_object_type"] = rows_by_type;
  out["tracks_by_object_type"] = tracks_by_type;
  out["tracks_by_category"] = tracks_by_category;
  out["rows_by_category"] = rows_by_category;
  out["scored_track_ids"] = s.scored_track_ids;
  out["num_observed_rows"] = s.num_observed_rows;
  out["num_future_rows"] = s.num_future_rows;
  out["tracks_at_current_step"] = s.tracks_at_current_step;
  out["max_timestep"] = s.max_timestep;
  out["has_future"] = s.has_future;
  out["num_lane_segments"] = s.num_lane_segments;
  out["num_intersection_lanes"] = s.num_intersection_lanes;
  out["num_pedestrian_crossings"] = s.num_pedestrian_crossings;
  out["num_drivable_areas"] = s.num_drivable_areas;
  return out;
}

void print_text(const av2::ScenarioSummary& s, const std::string& split) {
  std::printf("scenario %s%s\n", s.scenario_id.c_str(),
              split.empty() ? "" : (" (" + split + ")").c_str());
  std::printf("  city %s, focal track %s, %ld tracks, %ld rows (%ld observed, %ld future)\n",
              s.city.c_str(), s.focal_track_id.c_str(), static_cast<long>(s.num_tracks),
              static_cast<long>(s.num_rows), static_cast<long>(s.num_observed_rows),
              static_cast<long>(s.num_future_rows));
  std::printf("  tracks by type:");
  for (int type = 0; type < av2::kNumObjectTypes; ++type) {
    if (s.tracks_by_object_type[type] == 0) continue;
    std::printf(" %s %ld (%ld rows)",
                std::string(av2::to_string(static_cast<av2::ObjectType>(type))).c_str(),
                static_cast<long>(s.tracks_by_object_type[type]),
                static_cast<long>(s.rows_by_object_type[type]));
  }
  std::printf("\n  tracks by category: 0 fragment %ld, 1 unscored %ld, 2 scored %ld, 3 focal %ld\n",
              static_cast<long>(s.tracks_by_category[0]), static_cast<long>(s.tracks_by_category[1]),
              static_cast<long>(s.tracks_by_category[2]), static_cast<long>(s.tracks_by_category[3]));
  std::string scored;
  for (const auto& id : s.scored_track_ids) scored += (scored.empty() ? "" : ", ") + id;
  std::printf("  scored actors (%zu): %s\n", s.scored_track_ids.size(), scored.c_str());
  std::printf("  steps: observed 0..49, future %s; %ld tracks present at t=49\n",
              s.has_future ? ("50.." + std::to_string(s.max_timestep)).c_str() : "absent (test split)",
              static_cast<long>(s.tracks_at_current_step));
  std::printf("  map: %ld lane segments (%ld in intersections), %ld pedestrian crossings, "
              "%ld drivable areas\n",
              static_cast<long>(s.num_lane_segments), static_cast<long>(s.num_intersection_lanes),
              static_cast<long>(s.num_pedestrian_crossings), static_cast<long>(s.num_drivable_areas));
}

int run_inspect(const InspectOptions& options) {
  auto source = av2::ScenarioSource::open(options.path);
  if (!source) throw CommandError(source.error());

  // A single scenario that fails to load is a failed command (one error line), not a data set
  // with a skip.
  const bool single = source->size() + static_cast<int64_t>(source->skipped().size()) == 1;
  if (single && source->size() == 1) {
    if (auto loaded = source->load(0); !loaded) throw CommandError(loaded.error());
  }
  nlohmann::ordered_json scenarios_json = nlohmann::ordered_json::array();
  int64_t loaded_count = 0, total_tracks = 0, total_rows = 0, total_scored = 0, total_lanes = 0;
  std::array<int64_t, av2::kNumTrackCategories> total_by_category{};
  Status walked = source->for_each([&](int64_t i, av2::LoadedScenario& loaded_scenario) -> Status {
    const av2::LoadedScenario* loaded = &loaded_scenario;
    const av2::ScenarioFiles& files = source->files()[static_cast<size_t>(i)];
    const auto summary = av2::summarize(loaded->scenario, loaded->map);
    ++loaded_count;
    total_tracks += summary.num_tracks;
    total_rows += summary.num_rows;
    total_scored += static_cast<int64_t>(summary.scored_track_ids.size());
    total_lanes += summary.num_lane_segments;
    for (int c = 0; c < av2::kNumTrackCategories; ++c) {
      total_by_category[c] += summary.tracks_by_category[c];
    }
    if (options.json) {
      auto entry = to_json(summary);
      entry["split"] = files.split;
      entry["path"] = files.dir.string();
      scenarios_json.push_back(std::move(entry));
    } else {
      print_text(summary, files.split);
    }
    return {};
  });
  if (!walked) throw CommandError(walked.message());
  const std::vector<av2::SkippedScenario>& skipped = source->skipped();
  if (single && loaded_count == 0) throw CommandError(skipped.front().error);

  if (options.json) {
    nlohmann::ordered_json out;
    out["scenarios"] = std::move(scenarios_json);
    nlohmann::ordered_json skipped_json = nlohmann::ordered_json::array();
    for (const auto& s : skipped) {
      skipped_json.push_back({{"path", s.path.string()}, {"error", s.error}});
    }
    out["skipped"] = std::move(skipped_json);
    out["totals"] = {{"scenarios", loaded_count},     {"skipped", skipped.size()},
                     {"tracks", total_tracks},        {"rows", total_rows},
                     {"scored_actors", total_scored}, {"lane_segments", total_lanes}};
    std::cout << out.dump(2) << "\n";
  } else if (!single) {
    std::printf("total: %ld scenarios, %ld tracks (categories 0/1/2/3: %ld/%ld/%ld/%ld), %ld rows, "
                "%ld scored actors, %ld lane segments; %zu skipped\n",
                static_cast<long>(loaded_count), static_cast<long>(total_tracks),
                static_cast<long>(total_by_category[0]), static_cast<long>(total_by_category[1]),
                static_cast<long>(total_by_category[2]), static_cast<long>(total_by_category[3]),
                static_cast<long>(total_rows), static_cast<long>(total_scored),
                static_cast<long>(total_lanes), skipped.size());
    for (const auto& s : skipped) std::printf("  skipped %s: %s\n", s.path.c_str(), s.error.c_str());
  }
  return loaded_count > 0 ? 0 : 1;
}

}  // namespace

Command add_inspect_command(CLI::App& root) {
  auto options = std::make_shared<InspectOptions>();
  Command command;
  command.app = root.add_subcommand("inspect", "Summarise AV2 scenarios (a data set, a folder or a file)");
  command.app->add_option("path", options->path, "data set tree, scenario folder or scenario parquet")
      ->required();
  command.app->add_flag("--json", options->json, "print JSON instead of text");
  command.run = [options] { return run_inspect(*options); };
  return command;
}

}  // namespace jp::cli
