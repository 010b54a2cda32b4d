// The interaction benchmark (`--preset interaction`, docs/synth.md): same observed past for both
// forced outcomes, labels that match the simulated order of passage, the side file's round trip
// and validation, both outcomes in a small data set, determinism; and the default generator left
// byte-identical by the interaction mode. MeasureInteractionBenchmark prints the figures of
// docs/synth.md (JP_SYNTH_MEASURE_SCENES scenes, 40 by default).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <bit>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/core/dir_lock.h"
#include "jp/core/file_util.h"
#include "jp/synth/dataset_writer.h"
#include "jp/synth/generator.h"
#include "jp/synth/interaction_label.h"
#include "support/shared_dir.h"

namespace jp::synth {
namespace {

namespace fs = std::filesystem;

uint64_t fnv1a(uint64_t h, const std::string& bytes) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

// Hash over relative paths and contents of every scenario file under root (not the lock, not
// the data set's manifest synth.json, which is younger than this hash).
uint64_t tree_hash(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (!entry.is_regular_file() || entry.path().filename() == jp::kDirLockName ||
        entry.path().filename() == kDatasetManifestName) {
      continue;
    }
    std::ifstream in(entry.path(), std::ios::binary);
    files[fs::relative(entry.path(), root).generic_string()] =
        std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  uint64_t h = 0xcbf29ce484222325ULL;
  for (const auto& [path, contents] : files) h = fnv1a(fnv1a(h, path), contents);
  return h;
}

// The default preset writes the same bytes as before the interaction mode existed.
TEST(SynthInteraction, DefaultPresetBytesUnchanged) {
  const fs::path root = jp::testing::make_temp_dir("jp-synth-golden");
  DatasetConfig config;
  config.out_dir = root / "data";
  config.num_scenarios = 12;
  config.splits = {0.5, 0.25, 0.25};
  config.generator.seed = 7;
  config.show_progress = false;
  ASSERT_TRUE(write_dataset(config));
  const uint64_t hash = tree_hash(config.out_dir);
  std::printf("default preset tree hash: 0x%016llx\n", static_cast<unsigned long long>(hash));
  EXPECT_EQ(hash, 0xa67d9f7e13dc7223ULL);
}


constexpr int kPast = av2::kNumObservedSteps;

GeneratorConfig interaction_config(uint64_t seed, std::vector<LayoutKind> layouts, int forced) {
  auto config = preset_config("interaction", seed);
  EXPECT_TRUE(config) << config.error();
  config->layouts = std::move(layouts);
  config->forced_outcome = forced;
  return *config;
}

bool same_bits(double a, double b) { return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b); }

// Rows at timesteps 0..49 of every track, keyed by track id, with type and category.
std::map<std::string, std::string> past_rows(const av2::Scenario& scenario) {
  std::map<std::string, std::string> out;
  for (const av2::Track& track : scenario.tracks) {
    std::string text = std::to_string(static_cast<int>(track.object_type)) + "/" +
                       std::to_string(static_cast<int>(track.category));
    bool any = false;
    for (const av2::ObjectState& s : track.states) {
      if (s.timestep >= kPast) continue;
      any = true;
      char row[256];
      std::snprintf(row, sizeof(row), ";%d,%d,%a,%a,%a,%a,%a", s.timestep, s.observed ? 1 : 0, s.x_W,
                    s.y_W, s.heading_W, s.vx_W, s.vy_W);
      text += row;
    }
    if (any) out[track.track_id] = text;
  }
  return out;
}

const av2::Track* find_track(const av2::Scenario& scenario, const std::string& id) {
  for (const av2::Track& track : scenario.tracks) {
    if (track.track_id == id) return &track;
  }
  return nullptr;
}

// Checks a generated interaction scene: label valid, actors fully observed scored tracks,
// pass steps and order recomputed from the truth.
void check_label_against_truth(const GeneratedScenario& g) {
  ASSERT_TRUE(g.interaction.has_value());
  const InteractionLabel& label = *g.interaction;
  EXPECT_TRUE(label.validate()) << label.validate().message();
  EXPECT_EQ(label.scenario_id, g.scenario.scenario_id);
  for (int m = 0; m < 2; ++m) {
    const av2::Track* track = find_track(g.scenario, label.actors[static_cast<size_t>(m)]);
    ASSERT_NE(track, nullptr) << label.actors[static_cast<size_t>(m)];
    EXPECT_TRUE(track->category == av2::TrackCategory::kFocalTrack ||
                track->category == av2::TrackCategory::kScoredTrack);
    EXPECT_EQ(track->states.size(), static_cast<size_t>(av2::kNumTimesteps));
    const int agent = g.interaction_agents[static_cast<size_t>(m)];
    bool mapped = false;
    for (size_t k = 0; k < g.scenario.tracks.size(); ++k) {
      if (g.scenario.tracks[k].track_id == track->track_id) mapped = g.track_agent[k] == agent;
    }
    EXPECT_TRUE(mapped);
    const int step = interaction_pass_step(g.truth[static_cast<size_t>(agent)], label.conflict_point[0],
                                           label.conflict_point[1]);
    EXPECT_EQ(step, label.pass_steps[static_cast<size_t>(m)]);
  }
  EXPECT_EQ(find_track(g.scenario, label.actors[0])->category, av2::TrackCategory::kFocalTrack);
  EXPECT_LT(label.pass_steps[static_cast<size_t>(label.outcome)],
            label.pass_steps[static_cast<size_t>(1 - label.outcome)]);
  EXPECT_GE(std::min(label.pass_steps[0], label.pass_steps[1]), kPast);
}

// (a) Forcing the outcome to 0 and to 1 gives the same tracks and truth for timesteps 0..49,
// and labels whose order differs and matches the simulated passage.
TEST(SynthInteraction, ForcedOutcomesShareThePastAndSwapTheOrder) {
  std::array<int, 2> kinds = {0, 0};
  int scenes = 0;
  for (const auto& [seed, layout] : std::vector<std::pair<uint64_t, LayoutKind>>{
           {3, LayoutKind::kIntersection}, {4, LayoutKind::kTJunction}, {5, LayoutKind::kIntersection}}) {
    const ScenarioGenerator g0(interaction_config(seed, {layout}, 0));
    const ScenarioGenerator g1(interaction_config(seed, {layout}, 1));
    for (int64_t index = 0; index < 4; ++index) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " index " + std::to_string(index));
      const GeneratedScenario a = g0.generate(index);
      const GeneratedScenario b = g1.generate(index);
      ++scenes;
      check_label_against_truth(a);
      check_label_against_truth(b);
      ASSERT_TRUE(a.interaction && b.interaction);
      EXPECT_EQ(a.interaction->outcome, 0);
      EXPECT_EQ(b.interaction->outcome, 1);
      EXPECT_EQ(a.interaction->actors, b.interaction->actors);
      EXPECT_EQ(a.interaction->kind, b.interaction->kind);
      EXPECT_EQ(a.interaction->conflict_point, b.interaction->conflict_point);
      EXPECT_EQ(a.interaction_agents, b.interaction_agents);
      ++kinds[static_cast<size_t>(a.interaction->kind)];
      // The observed past: every track, every field.
      EXPECT_EQ(a.scenario.city, b.scenario.city);
      EXPECT_EQ(a.scenario.focal_track_id, b.scenario.focal_track_id);
      EXPECT_EQ(a.scenario.start_timestamp_ns, b.scenario.start_timestamp_ns);
      EXPECT_TRUE(a.map == b.map);
      EXPECT_EQ(a.attempts, b.attempts);
      EXPECT_TRUE(past_rows(a.scenario) == past_rows(b.scenario));
      // The noise-free truth of every agent seen before timestep 50.
      int compared = 0;
      for (size_t i = 0; i < std::min(a.truth.size(), b.truth.size()); ++i) {
        if (a.truth[i].first_step < 0 || a.truth[i].first_step >= kPast) continue;
        ASSERT_EQ(a.truth[i].first_step, b.truth[i].first_step);
        for (int t = 0; t < kPast; ++t) {
          const TruthState& x = a.truth[i].states[static_cast<size_t>(t)];
          const TruthState& y = b.truth[i].states[static_cast<size_t>(t)];
          ASSERT_EQ(x.present, y.present);
          ASSERT_TRUE(same_bits(x.x, y.x) && same_bits(x.y, y.y) && same_bits(x.heading, y.heading) &&
                      same_bits(x.vx, y.vx) && same_bits(x.vy, y.vy))
              << "agent " << i << " step " << t;
        }
        ++compared;
      }
      EXPECT_GT(compared, 5);
      // ... and the futures differ: the other actor goes first.
      const int actor0 = a.interaction_agents[0];
      bool differs = false;
      for (int t = kPast; t < av2::kNumTimesteps; ++t) {
        differs = differs || !same_bits(a.truth[static_cast<size_t>(actor0)].states[static_cast<size_t>(t)].x,
                                        b.truth[static_cast<size_t>(actor0)].states[static_cast<size_t>(t)].x);
      }
      EXPECT_TRUE(differs);
    }
  }
  EXPECT_EQ(scenes, 12);
  EXPECT_EQ(kinds[0], 12) << "the preset places junction_order pairs only";
}

// (b) Labels on disk: train and val carry them, test does not; they read back equal and agree
// with the parquet's tracks and the generator's truth.
TEST(SynthInteraction, LabelsOnDiskRoundTripAndMatchTheTracks) {
  const fs::path root = jp::testing::make_temp_dir("jp-synth-labels");
  DatasetConfig config;
  config.out_dir = root / "data";
  config.num_scenarios = 10;
  config.splits = {0.6, 0.2, 0.2};
  config.generator = interaction_config(21, {LayoutKind::kIntersection, LayoutKind::kTJunction}, -1);
  config.show_progress = false;
  const auto summary = write_dataset(config);
  ASSERT_TRUE(summary) << summary.error();
  EXPECT_EQ(summary->interaction_labels, 8);
  const ScenarioGenerator generator(config.generator);
  for (int64_t index = 0; index < config.num_scenarios; ++index) {
    const GeneratedScenario g = generator.generate(index);
    const std::string& id = g.scenario.scenario_id;
    const std::string split = index < 6 ? "train" : index < 8 ? "val" : "test";
    const fs::path dir = config.out_dir / split / id;
    const fs::path label_path = dir / ("interaction_" + id + ".json");
    SCOPED_TRACE(label_path.string());
    if (split == "test") {
      EXPECT_FALSE(fs::exists(label_path));
      continue;
    }
    ASSERT_TRUE(fs::exists(label_path));
    const auto text = read_file_text(label_path);
    ASSERT_TRUE(text);
    EXPECT_EQ(*text, interaction_label_to_json(*g.interaction));
    const auto label = read_interaction_label(label_path);
    ASSERT_TRUE(label) << label.error();
    EXPECT_EQ(label->scenario_id, id);
    EXPECT_EQ(label->kind, g.interaction->kind);
    EXPECT_EQ(label->actors, g.interaction->actors);
    EXPECT_EQ(label->conflict_point, g.interaction->conflict_point);
    EXPECT_EQ(label->outcome, g.interaction->outcome);
    EXPECT_EQ(label->pass_steps, g.interaction->pass_steps);
    av2::ScenarioFiles files;
    files.scenario_id = id;
    files.split = split;
    files.dir = dir;
    files.scenario_path = dir / ("scenario_" + id + ".parquet");
    files.map_path = dir / ("log_map_archive_" + id + ".json");
    const auto loaded = av2::load_scenario(files);
    ASSERT_TRUE(loaded) << loaded.error();
    for (int m = 0; m < 2; ++m) {
      const av2::Track* track = find_track(loaded->scenario, label->actors[static_cast<size_t>(m)]);
      ASSERT_NE(track, nullptr);
      EXPECT_EQ(track->states.size(), static_cast<size_t>(av2::kNumTimesteps));
      EXPECT_TRUE(track->category == av2::TrackCategory::kFocalTrack ||
                  track->category == av2::TrackCategory::kScoredTrack);
      // The observed centre stays within a few cm of the truth the pass step was measured on.
      const AgentRecord& truth = g.truth[static_cast<size_t>(g.interaction_agents[static_cast<size_t>(m)])];
      const int step = label->pass_steps[static_cast<size_t>(m)];
      const av2::ObjectState* state = track->state_at(step);
      ASSERT_NE(state, nullptr);
      const TruthState& s = truth.states[static_cast<size_t>(step)];
      EXPECT_LT(std::hypot(state->x_W - s.x, state->y_W - s.y), 0.5);
      EXPECT_EQ(interaction_pass_step(truth, label->conflict_point[0], label->conflict_point[1]), step);
    }
    EXPECT_EQ(loaded->scenario.focal_track_id, label->actors[0]);
  }
}

// (c) The preset: every scene is an interaction scene, both outcomes occur, roughly balanced.
TEST(SynthInteraction, PresetGivesBothOutcomesRoughlyBalanced) {
  const auto config = preset_config("interaction", 20240611);
  ASSERT_TRUE(config);
  const ScenarioGenerator generator(*config);
  std::array<int, 2> outcomes = {0, 0};
  std::array<int, 2> kinds = {0, 0};
  std::array<int, kNumLayoutKinds> layouts = {0, 0, 0, 0};
  constexpr int kScenes = 40;
  for (int64_t index = 0; index < kScenes; ++index) {
    const GeneratedScenario g = generator.generate(index);
    ASSERT_TRUE(g.interaction.has_value());
    check_label_against_truth(g);
    EXPECT_EQ(g.interaction->outcome, interaction_outcome_bit(config->seed, index));
    ++outcomes[static_cast<size_t>(g.interaction->outcome)];
    ++kinds[static_cast<size_t>(g.interaction->kind)];
    ++layouts[static_cast<size_t>(g.layout)];
  }
  std::printf("interaction preset, %d scenes: outcome 0 %d, outcome 1 %d; junction_order %d, merge_order %d; "
              "intersection %d, t_junction %d, merge %d\n",
              kScenes, outcomes[0], outcomes[1], kinds[0], kinds[1], layouts[0], layouts[1], layouts[2]);
  EXPECT_GE(outcomes[0], kScenes / 4);
  EXPECT_GE(outcomes[1], kScenes / 4);
  EXPECT_EQ(layouts[static_cast<size_t>(LayoutKind::kStraight)], 0);
  EXPECT_EQ(layouts[static_cast<size_t>(LayoutKind::kMerge)], 0);
  EXPECT_GT(layouts[static_cast<size_t>(LayoutKind::kIntersection)], 0);
  EXPECT_GT(layouts[static_cast<size_t>(LayoutKind::kTJunction)], 0);
}

// (d) Bad input: unknown preset, straight roads in interaction mode, bad forced outcome, and
// label files with a bad field (the error names the file and the field).
TEST(SynthInteraction, BadInputIsRejectedWithTheCause) {
  const auto unknown = preset_config("rush_hour", 1);
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().find("rush_hour"), std::string::npos) << unknown.error();
  EXPECT_EQ(unknown.error().find('\n'), std::string::npos);
  auto config = *preset_config("interaction", 1);
  config.layouts = {LayoutKind::kIntersection, LayoutKind::kStraight};
  const Status straight = config.validate();
  ASSERT_FALSE(straight);
  EXPECT_NE(straight.message().find("straight"), std::string::npos) << straight.message();
  config.layouts = {LayoutKind::kTJunction};
  config.forced_outcome = 2;
  EXPECT_FALSE(config.validate());
  // Nothing is written for an invalid configuration.
  const fs::path root = jp::testing::make_temp_dir("jp-synth-bad");
  DatasetConfig dataset;
  dataset.out_dir = root / "never";
  dataset.num_scenarios = 2;
  dataset.generator = config;
  dataset.show_progress = false;
  EXPECT_FALSE(write_dataset(dataset));
  EXPECT_FALSE(fs::exists(dataset.out_dir));

  InteractionLabel good;
  good.scenario_id = "0b1c2d3e-0000-4000-8000-000000000001";
  good.kind = InteractionLabelKind::kMergeOrder;
  good.actors = {"100123", "100456"};
  good.conflict_point = {1234.5, -987.25};
  good.outcome = 1;
  good.pass_steps = {80, 61};
  const std::string text = interaction_label_to_json(good);
  const auto parsed = parse_interaction_label(text, "good");
  ASSERT_TRUE(parsed) << parsed.error();
  EXPECT_EQ(parsed->actors, good.actors);
  EXPECT_EQ(parsed->conflict_point, good.conflict_point);
  EXPECT_EQ(parsed->pass_steps, good.pass_steps);
  EXPECT_EQ(parsed->outcome, 1);
  EXPECT_EQ(parsed->kind, InteractionLabelKind::kMergeOrder);
  const fs::path good_path = root / interaction_label_file_name(good.scenario_id);
  ASSERT_TRUE(write_interaction_label(good, good_path));
  EXPECT_TRUE(read_interaction_label(good_path));
  // A label that breaks a rule is not written.
  InteractionLabel bad = good;
  bad.pass_steps = {40, 61};
  EXPECT_FALSE(write_interaction_label(bad, root / "never.json"));
  EXPECT_FALSE(fs::exists(root / "never.json"));

  auto replace = [&](const std::string& from, const std::string& to) {
    std::string out = text;
    const size_t at = out.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return out.replace(at, from.size(), to);
  };
  const std::vector<std::pair<std::string, std::string>> cases = {
      {replace("\"jointpred-interaction/1\"", "\"jointpred-interaction/2\""), "format"},
      {replace("\"merge_order\"", "\"overtake\""), "kind"},
      {replace("\"outcome\": 1", "\"outcome\": 2"), "outcome"},
      {replace("\"outcome\": 1", "\"outcome\": 0"), "pass_steps"},
      {replace("[80, 61]", "[80, 61.5]"), "pass_steps"},
      {replace("[80, 61]", "[80, 30]"), "pass_steps"},
      {replace("[\"100123\", \"100456\"]", "[\"100123\"]"), "actors"},
      {replace("[\"100123\", \"100456\"]", "[\"100123\", \"100123\"]"), "actors"},
      {replace("[1234.500, -987.250]", "[1234.5, \"x\"]"), "conflict_point"},
      {replace("  \"outcome\": 1,\n", ""), "outcome"},
      {replace("\"outcome\": 1", "\"outcome\": 1, \"winner\": 0"), "winner"},
      {replace("\"scenario_id\": \"0b1c2d3e-0000-4000-8000-000000000001\"", "\"scenario_id\": \"other\""),
       "scenario_id"},
      {"{\"format\": ", "JSON"},
  };
  for (size_t k = 0; k < cases.size(); ++k) {
    const fs::path path = root / ("case" + std::to_string(k)) / interaction_label_file_name(good.scenario_id);
    fs::create_directories(path.parent_path());
    ASSERT_TRUE(write_file_atomic(path, cases[k].first));
    const auto label = read_interaction_label(path);
    ASSERT_FALSE(label) << "case " << k << " accepted:\n" << cases[k].first;
    EXPECT_NE(label.error().find(path.string()), std::string::npos) << label.error();
    EXPECT_NE(label.error().find(cases[k].second), std::string::npos) << label.error();
    EXPECT_EQ(label.error().find('\n'), std::string::npos) << label.error();
  }
  EXPECT_FALSE(read_interaction_label(root / "missing.json"));
}

// (e) Same seed, same bytes (labels included) whatever the thread count.
TEST(SynthInteraction, PresetIsDeterministicWhateverTheThreads) {
  const fs::path root = jp::testing::make_temp_dir("jp-synth-idet");
  uint64_t hashes[2] = {0, 0};
  for (int run = 0; run < 2; ++run) {
    DatasetConfig config;
    config.out_dir = root / (run == 0 ? "one" : "three");
    config.num_scenarios = 10;
    config.splits = {0.6, 0.2, 0.2};
    config.generator = *preset_config("interaction", 99);
    config.threads = run == 0 ? 1 : 3;
    config.show_progress = false;
    const auto summary = write_dataset(config);
    ASSERT_TRUE(summary) << summary.error();
    EXPECT_EQ(summary->interaction_labels, 8);
    hashes[run] = tree_hash(config.out_dir);
  }
  EXPECT_EQ(hashes[0], hashes[1]);
}

// The figures of docs/synth.md ("Interaction benchmark"): JP_SYNTH_MEASURE_SCENES scenes
// (default 40) of the preset, seed 20240611, each generated with both outcomes.
TEST(SynthInteraction, MeasureInteractionBenchmark) {
  int64_t scenes = 40;
  if (const char* env = std::getenv("JP_SYNTH_MEASURE_SCENES")) scenes = std::max(1, std::atoi(env));
  const auto config = preset_config("interaction", 20240611);
  ASSERT_TRUE(config);
  const InteractionMeasurement m = measure_interactions(*config, scenes);
  auto share = [&](int count) { return static_cast<double>(count) / static_cast<double>(m.scenes); };
  std::printf(
      "interaction benchmark, %d scenes (seed %llu): junction_order %d, merge_order %d; drawn outcome 0/1 %d/%d\n"
      "  same past for both outcomes %.3f, actors both scored %.3f, both outcomes plausible %.3f, "
      "genuine two-outcome %.3f\n"
      "  footprint collision of A and B: both-go-first recombination %.3f, both-yield recombination %.3f, "
      "same outcome %.3f; mean pass gap %.1f steps\n",
      m.scenes, static_cast<unsigned long long>(config->seed), m.kinds[0], m.kinds[1], m.drawn_outcomes[0],
      m.drawn_outcomes[1], share(m.same_past), share(m.actors_scored), share(m.both_plausible),
      share(m.genuine), share(m.cross_collisions), share(m.yield_collisions), share(m.same_collisions),
      m.mean_pass_gap_steps);
  EXPECT_EQ(m.genuine, m.scenes);
  EXPECT_EQ(m.same_collisions, 0);
  EXPECT_GT(share(m.cross_collisions), 0.3);
}

}  // namespace
}  // namespace jp::synth

