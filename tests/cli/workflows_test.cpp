// Everyday workflows through the binary, as a user runs them: splits kept by preprocessing,
// concurrent writers refused, cache bit flips detected, resumes of foreign checkpoints refused,
// out-of-range values skipped with their reason, configuration errors found before any work,
// evaluation of sets holding test-split scenes, checkpoints of every shape, thread defaults,
// one way to count, configurations found from any folder, stale temp files, Ctrl-C.
#include <gtest/gtest.h>

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "jp/av2/scenario.h"
#include "jp/core/dir_lock.h"
#include "jp/core/file_util.h"
#include "support/run_binary.h"
#include "support/shared_dir.h"

namespace {

namespace fs = std::filesystem;
using jp::testing::RunResult;

RunResult run(const std::string& args) {
  return jp::testing::run_binary(JP_BINARY, "--log-level warn " + args);
}
// The binary run from another working directory (not the repository root).
RunResult run_in(const fs::path& cwd, const std::string& args) {
  return jp::testing::run_binary("cd " + cwd.string() + " && " + std::string(JP_BINARY),
                                 "--log-level warn " + args);
}

int64_t lines(const std::string& text) { return jp::testing::count_lines(text); }

// A small, fast model: the workflows, not the learning, are under test.
const std::string kTiny =
    " --set model.d_embed=16 --set model.n_scene_layer=1 --set model.n_scene_head=2"
    " --set run.batch_size=4 --set data.max_train_scenes=8 --set data.max_val_scenes=4"
    " --set run.epochs=1";

std::string config() { return (jp::testing::source_dir() / "configs" / "simpl_small.yaml").string(); }

std::vector<fs::path> scenario_dirs(const fs::path& split) {
  std::vector<fs::path> out;
  for (const auto& entry : fs::directory_iterator(split)) {
    if (entry.is_directory()) out.push_back(entry.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

fs::path scenario_parquet(const fs::path& dir) {
  return dir / ("scenario_" + dir.filename().string() + ".parquet");
}

class Workflows : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(jp::testing::make_temp_dir("jp-workflows"));
    const auto synth = run("synth --out " + (*dir_ / "data").string() +
                           " --scenarios 24 --seed 5 --splits train=0.5,val=0.25,test=0.25 --quiet");
    ASSERT_EQ(synth.exit_code, 0) << synth.err;
    // One trained SIMPL run for the tests that need a checkpoint.
    const auto trained = run("train --config " + config() + " --data " + data() + " --out " +
                             path("base-run") + kTiny);
    ASSERT_EQ(trained.exit_code, 0) << trained.err;
  }
  static fs::path* dir_;
  static std::string path(const std::string& name) { return (*dir_ / name).string(); }
  static std::string data() { return path("data"); }
};
fs::path* Workflows::dir_ = nullptr;

// ---- 1. Splits survive preprocessing --------------------------------------------------------

TEST_F(Workflows, PreprocessKeepsTheSplitsAndTrainUsesThem) {
  const fs::path cache = path("split-cache");
  const auto pre = run("preprocess --data " + data() + " --out " + cache.string());
  ASSERT_EQ(pre.exit_code, 0) << pre.err;
  EXPECT_FALSE(fs::exists(cache / "manifest.json")) << "a tree must not become one merged cache";
  for (const char* split : {"train", "val", "test"}) {
    const auto manifest = nlohmann::json::parse(jp::read_file_text(cache / split / "manifest.json").value());
    EXPECT_EQ(manifest["num_scenes"].get<size_t>(), scenario_dirs(fs::path(data()) / split).size())
        << split;
  }
  EXPECT_NE(pre.out.find("cache root"), std::string::npos) << pre.out;
  // The cache root trains with its val split; one cache alone needs the explicit choice.
  const auto root = run("train --config " + config() + " --data " + cache.string() + " --out " +
                        path("split-run") + kTiny);
  ASSERT_EQ(root.exit_code, 0) << root.err;
  const auto metrics = jp::read_file_text(fs::path(path("split-run")) / "metrics.jsonl").value();
  EXPECT_NE(metrics.find("\"val_scenes\":4"), std::string::npos) << metrics;
  const auto alone = run("train --config " + config() + " --data " + (cache / "train").string() +
                         " --out " + path("no-val-run") + kTiny);
  EXPECT_EQ(alone.exit_code, 1);
  EXPECT_EQ(lines(alone.err), 1) << alone.err;
  EXPECT_NE(alone.err.find("no validation split"), std::string::npos) << alone.err;
  EXPECT_FALSE(fs::exists(path("no-val-run"))) << "refused before the run folder is created";
  const auto explicit_choice = run("train --config " + config() + " --data " +
                                   (cache / "train").string() + " --no-val --out " +
                                   path("no-val-run") + kTiny);
  ASSERT_EQ(explicit_choice.exit_code, 0) << explicit_choice.err;
  EXPECT_FALSE(fs::exists(fs::path(path("no-val-run")) / "best.ckpt"));
  // The choice is part of the run (data.validate=false): a resume keeps it without the flag.
  const auto resumed = run("train --resume --data " + (cache / "train").string() + " --out " +
                           path("no-val-run") + " --set run.epochs=2");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.out.find("trained 2 epochs"), std::string::npos) << resumed.out;
  // --val-data gives the validation set apart.
  const auto apart = run("train --config " + config() + " --data " + (cache / "train").string() +
                         " --val-data " + (cache / "val").string() + " --out " +
                         path("val-data-run") + kTiny);
  ASSERT_EQ(apart.exit_code, 0) << apart.err;
  EXPECT_TRUE(fs::exists(fs::path(path("val-data-run")) / "best.ckpt"));
}

// ---- 2. Two writers, one folder ------------------------------------------------------------

TEST_F(Workflows, ASecondWriterIsRefusedBeforeItWritesAnything) {
  // This test process holds the folders as another writer would.
  const fs::path run_dir = path("locked-run");
  auto held_run = jp::DirLock::acquire(run_dir, "run folder");
  ASSERT_TRUE(held_run) << held_run.error();
  const auto train = run("train --config " + config() + " --data " + data() + " --out " +
                         run_dir.string() + kTiny);
  EXPECT_EQ(train.exit_code, 1);
  EXPECT_EQ(lines(train.err), 1) << train.err;
  EXPECT_NE(train.err.find("is being written by another process (pid " +
                           std::to_string(::getpid())), std::string::npos) << train.err;
  EXPECT_EQ(std::distance(fs::directory_iterator(run_dir), fs::directory_iterator()), 1)
      << "only the lock file";

  const fs::path cache = path("locked-cache");
  auto held_cache = jp::DirLock::acquire(cache / "train", "scene cache");
  ASSERT_TRUE(held_cache);
  const auto pre = run("preprocess --data " + data() + " --out " + cache.string());
  EXPECT_EQ(pre.exit_code, 1);
  EXPECT_EQ(lines(pre.err), 1) << pre.err;
  EXPECT_NE(pre.err.find("scene cache is being written by another process"), std::string::npos)
      << pre.err;
  EXPECT_FALSE(fs::exists(cache / "train" / "manifest.json"));
  EXPECT_FALSE(fs::exists(cache / "train" / "shard_00000.jps"));

  const fs::path synth_dir = path("locked-synth");
  auto held_synth = jp::DirLock::acquire(synth_dir, "synthetic data set");
  ASSERT_TRUE(held_synth);
  const auto synth = run("synth --out " + synth_dir.string() + " --scenarios 2 --seed 1 --quiet");
  EXPECT_NE(synth.exit_code, 0);
  EXPECT_EQ(lines(synth.err), 1) << synth.err;
  EXPECT_FALSE(fs::exists(synth_dir / "train"));
}

TEST_F(Workflows, TwoPreprocessRunsAtOnceNeverMixTheirData) {
  // Started together into one cache: one may be refused, and whatever ends complete is one run's.
  const fs::path cache = path("race-cache");
  const fs::path tree_b = path("race-tree-b");
  const auto synth = run("synth --out " + tree_b.string() + " --scenarios 8 --seed 99 --quiet "
                         "--splits train=1,val=0,test=0");
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  auto a = jp::testing::spawn_binary(JP_BINARY, {"--log-level", "warn", "preprocess", "--data",
                                                 (fs::path(data()) / "train").string(), "--out",
                                                 cache.string(), "--shard-size", "1"},
                                     {}, path("race-a.out"), path("race-a.err"));
  auto b = jp::testing::spawn_binary(JP_BINARY, {"--log-level", "warn", "preprocess", "--data",
                                                 (tree_b / "train").string(), "--out",
                                                 cache.string(), "--shard-size", "1"},
                                     {}, path("race-b.out"), path("race-b.err"));
  const int ra = jp::testing::wait_for(a, 120), rb = jp::testing::wait_for(b, 120);
  ASSERT_TRUE((ra == 0 || ra == 1) && (rb == 0 || rb == 1)) << ra << " " << rb;
  EXPECT_TRUE(ra == 0 || rb == 0);
  for (const auto& [code, err] : {std::pair{ra, path("race-a.err")}, std::pair{rb, path("race-b.err")}}) {
    if (code == 1) {
      EXPECT_NE(jp::testing::read_text_file(err).find("being written by another process"),
                std::string::npos);
    }
  }
  // The cache that stands holds one data set: the ids of the manifest's scenes are all of A's
  // or all of B's (the dataset check happens when training reads it).
  const auto manifest = nlohmann::json::parse(jp::read_file_text(cache / "manifest.json").value());
  const auto a_count = scenario_dirs(fs::path(data()) / "train").size();
  const auto b_count = scenario_dirs(tree_b / "train").size();
  const auto n = manifest["num_scenes"].get<size_t>();
  EXPECT_TRUE(n == a_count || n == b_count) << n;
}

// ---- 3. Cache integrity --------------------------------------------------------------------

TEST_F(Workflows, AFlippedBitInACacheRecordIsDetected) {
  const fs::path cache = path("flip-cache");
  ASSERT_EQ(run("preprocess --data " + data() + " --out " + cache.string()).exit_code, 0);
  const fs::path shard = cache / "train" / "shard_00000.jps";
  std::vector<uint8_t> bytes = jp::read_file_bytes(shard).value();
  // A mantissa bit in the middle of the shard (inside some record's arrays).
  bytes[bytes.size() / 2 + 3] ^= 0x04;
  ASSERT_TRUE(jp::write_file_atomic(shard, bytes));
  const auto train = run("train --config " + config() + " --data " + cache.string() + " --out " +
                         path("flip-run") + kTiny + " --set data.max_train_scenes=0");
  EXPECT_EQ(train.exit_code, 1);
  EXPECT_EQ(lines(train.err), 1) << train.err;
  EXPECT_NE(train.err.find("shard_00000.jps: record"), std::string::npos) << train.err;
  EXPECT_NE(train.err.find("checksum mismatch"), std::string::npos) << train.err;
}

// ---- 4. A resumed run is the run it claims to be -------------------------------------------

TEST_F(Workflows, ResumeRefusesACheckpointOfAnotherRun) {
  const fs::path simpl = path("resume-simpl"), mlp = path("resume-mlp");
  ASSERT_EQ(run("train --config " + config() + " --data " + data() + " --out " + simpl.string() +
                kTiny).exit_code, 0);
  const auto other = run("train --config " + config() + " --data " + data() + " --out " +
                         mlp.string() + kTiny + " --set model.decoder=multi_mlp --set loss.kind=scene");
  ASSERT_EQ(other.exit_code, 0) << other.err;
  fs::copy_file(mlp / "last.ckpt", simpl / "last.ckpt", fs::copy_options::overwrite_existing);
  const std::string before = jp::read_file_text(simpl / "metrics.jsonl").value();
  const auto resumed = run("train --resume --data " + data() + " --out " + simpl.string() +
                           " --set run.epochs=2");
  EXPECT_EQ(resumed.exit_code, 1);
  EXPECT_EQ(lines(resumed.err), 1) << resumed.err;
  EXPECT_NE(resumed.err.find("is not the checkpoint of the run"), std::string::npos) << resumed.err;
  EXPECT_NE(resumed.err.find("model.decoder: multi_mlp"), std::string::npos) << resumed.err;
  EXPECT_EQ(jp::read_file_text(simpl / "metrics.jsonl").value(), before);
  // The run's own checkpoint resumes; a key that defines the run cannot change on the way.
  fs::copy_file(path("base-run") + "/last.ckpt", simpl / "last.ckpt",
                fs::copy_options::overwrite_existing);
  const auto changed = run("train --resume --data " + data() + " --out " + simpl.string() +
                           " --set run.epochs=2 --set optim.lr=0.5");
  EXPECT_EQ(changed.exit_code, 1);
  EXPECT_NE(changed.err.find("cannot change on resume (optim.lr"), std::string::npos) << changed.err;
  // The keys a resume may change, listed from the one list resumable_key() reads.
  EXPECT_NE(changed.err.find("only run.epochs, run.threads, run.device, run.workers, "
                             "run.val_every, run.val_batch_size, model.fusion_path may"),
            std::string::npos)
      << changed.err;
  const auto further = run("train --resume --data " + data() + " --out " + simpl.string() +
                           " --set run.epochs=2");
  EXPECT_EQ(further.exit_code, 0) << further.err;
}

// ---- 5. Out-of-range values ----------------------------------------------------------------

// A copy of the data set whose first val scenario has the given corruption.
fs::path corrupted_tree(const fs::path& root, const fs::path& source,
                        const std::function<void(jp::av2::Scenario&)>& corrupt) {
  fs::copy(source, root, fs::copy_options::recursive);
  const fs::path victim = scenario_dirs(root / "val").front();
  auto scenario = jp::av2::Scenario::load(scenario_parquet(victim)).value();
  corrupt(scenario);
  EXPECT_TRUE(jp::av2::write_scenario(scenario, scenario_parquet(victim)));
  return victim;
}

TEST_F(Workflows, OutOfRangeCoordinatesAreSkippedWithTheirReason) {
  struct Case {
    const char* name;
    std::function<void(jp::av2::Scenario&)> corrupt;
    const char* reason;
  };
  const std::vector<Case> cases = {
      {"one-row", [](jp::av2::Scenario& s) { s.tracks.back().states.front().x_W = 1e80; },
       "out of bounds"},
      {"all-rows",
       [](jp::av2::Scenario& s) {
         for (auto& t : s.tracks) {
           for (auto& st : t.states) st.x_W = st.y_W = 1e300;
         }
       },
       "out of bounds"},
      {"speed", [](jp::av2::Scenario& s) { s.tracks.front().states.back().vx_W = 1e6; },
       "velocity"},
      {"heading", [](jp::av2::Scenario& s) { s.tracks.front().states.back().heading_W = 1e10; },
       "heading"},
      {"far", [](jp::av2::Scenario& s) { s.tracks.back().states.back().y_W += 5e6; },
       "from the focal track"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path root = path(std::string("bad-") + c.name);
    const fs::path victim = corrupted_tree(root, data(), c.corrupt);
    const std::string id = victim.filename().string();
    const auto inspect = run("inspect " + victim.string());
    EXPECT_EQ(inspect.exit_code, 1);
    EXPECT_EQ(lines(inspect.err), 1) << inspect.err;
    EXPECT_NE(inspect.err.find(c.reason), std::string::npos) << inspect.err;
    const auto pre = run("preprocess --data " + root.string() + " --out " + (root / "cache").string());
    EXPECT_EQ(pre.exit_code, 0) << pre.err;
    EXPECT_NE(pre.out.find("  " + id + ": "), std::string::npos) << pre.out;
    const auto predict = run("predict --checkpoint " + path("base-run") + "/last.ckpt --data " +
                             (root / "val").string() + " --out " + (root / "preds.json").string());
    ASSERT_EQ(predict.exit_code, 0) << predict.err;
    const auto preds = nlohmann::json::parse(jp::read_file_text(root / "preds.json").value());
    EXPECT_EQ(preds.size(), scenario_dirs(root / "val").size() - 1);
  }
}

TEST_F(Workflows, NonFiniteLossNamesTheScenariosAndTheTrueCheckpointState) {
  // A learning rate no model survives: the first step's update is inf, the next loss NaN.
  const auto r = run("train --config " + config() + " --data " + data() + " --out " +
                     path("nan-run") + kTiny + " --set optim.lr=1e30 --set data.augment=false");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("non-finite loss"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(scenarios: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no checkpoint was written yet"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(fs::path(path("nan-run")) / "last.ckpt"));
}

// ---- 6. Configuration values ---------------------------------------------------------------

TEST_F(Workflows, EveryConfigurationErrorIsOneLineNamingTheKeyBeforeAnyWork) {
  const fs::path dir = path("configs");
  fs::create_directories(dir);
  ASSERT_TRUE(jp::write_file_atomic(dir / "dup.yaml", "run:\n  epochs: 2\n  epochs: 3\n"));
  ASSERT_TRUE(jp::write_file_atomic(dir / "dup2.yaml", "model:\n  d_embed: 16\nmodel.d_embed: 32\n"));
  ASSERT_TRUE(jp::write_file_atomic(dir / "empty.yaml", ""));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--config " + (dir / "dup.yaml").string(), "run.epochs: given twice"},
      {"--config " + (dir / "dup2.yaml").string(), "model.d_embed: given twice"},
      {"--config " + (dir / "empty.yaml").string(), "no configuration keys"},
      {"--config " + config() + " --set model.pred_steps=1000", "model.pred_steps must be in [1, 60]"},
      {"--config " + config() + " --set model.d_embed=100000000000", "model.d_embed must be in"},
      {"--config " + config() + " --set model.num_modes=0", "model.num_modes must be in"},
      {"--config " + config() + " --set optim.lr=inf", "optim.lr: 'inf' is not a finite number"},
      {"--config " + config() + " --set run.batch_size=-1", "run.batch_size must be in"},
  };
  for (const auto& [args, message] : cases) {
    const fs::path out = dir / "run";
    const auto r = run("train " + args + " --data " + data() + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 1) << args;
    EXPECT_EQ(lines(r.err), 1) << args << ": " << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << args << ": " << r.err;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
}

TEST_F(Workflows, ExperimentRefusesTooFewTimingScenesBeforeTraining) {
  const fs::path out = path("exp-timing");
  const auto r = run("experiment --models marginal_recombination --data " + data() + " --out " +
                     out.string() + " --timing-scenes 2 --set run.epochs=1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("timing scenes cannot give Table II"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out / "runs")) << "nothing trained";
  EXPECT_FALSE(fs::exists(out / "cache")) << "nothing preprocessed";
}

// An unusable device is one line before any work: no run folder, no cache, no prediction file.
// (This machine class has no GPU: `cuda` is unusable here; a typo is unusable everywhere.)
TEST_F(Workflows, AnUnusableDeviceIsOneLineBeforeAnyWork) {
  const fs::path out = path("device-run");
  for (const std::string device : {"cuda", "cuda:3", "gpu", "cuda:x"}) {
    const auto train = run("train --config " + config() + " --data " + data() + " --out " +
                           out.string() + " --device " + device + kTiny);
    EXPECT_EQ(train.exit_code, 1) << device;
    EXPECT_EQ(lines(train.err), 1) << device << ": " << train.err;
    EXPECT_NE(train.err.find("device"), std::string::npos) << train.err;
    EXPECT_FALSE(fs::exists(out)) << device;
    const auto predict = run("predict --checkpoint " + path("base-run") + "/last.ckpt --data " +
                             data() + " --out " + path("device.json") + " --device " + device);
    EXPECT_EQ(predict.exit_code, 1) << device;
    EXPECT_EQ(lines(predict.err), 1) << device << ": " << predict.err;
    EXPECT_NE(predict.err.find("device '" + device + "'"), std::string::npos) << predict.err;
    EXPECT_FALSE(fs::exists(path("device.json")));
  }
}

// ---- 7. Evaluating a set that holds test-split scenes --------------------------------------

TEST_F(Workflows, EvalLeavesOutScenesWithoutGroundTruthAndCountsThem) {
  const size_t val = scenario_dirs(fs::path(data()) / "val").size();
  const size_t test = scenario_dirs(fs::path(data()) / "test").size();
  const size_t train = scenario_dirs(fs::path(data()) / "train").size();
  const std::string ckpt = path("base-run") + "/last.ckpt";
  const fs::path json = path("eval-all.json");
  const auto r = run("eval --checkpoint " + ckpt + " --data " + data() + " --json " + json.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(jp::read_file_text(json).value());
  EXPECT_EQ(j["coverage"]["scenarios_given"].get<size_t>(), train + val + test);
  EXPECT_EQ(j["coverage"]["without_ground_truth"].get<size_t>(), test);
  EXPECT_EQ(j["coverage"]["scenarios_evaluated"].get<size_t>(), train + val);
  EXPECT_NE(r.out.find("covers " + std::to_string(train + val) + " of " +
                       std::to_string(train + val + test) + " scenarios"), std::string::npos)
      << r.out;
  const auto strict = run("eval --checkpoint " + ckpt + " --data " + data() + " --strict");
  EXPECT_EQ(strict.exit_code, 1);
  EXPECT_EQ(lines(strict.err), 1) << strict.err;
  EXPECT_NE(strict.err.find("have no ground truth (test split) (--strict)"), std::string::npos)
      << strict.err;
}

TEST_F(Workflows, EvalAppliesTheScenarioIdRuleAndReportsBrokenGroundTruth) {
  // Predictions from the intact val split; then the same val split with one scenario whose file
  // names another id and one whose ground truth holds an impossible value.
  const fs::path root = path("eval-broken");
  fs::create_directories(root);
  fs::copy(fs::path(data()) / "val", root / "val", fs::copy_options::recursive);
  const auto preds = root / "preds.json";
  ASSERT_EQ(run("predict --checkpoint " + path("base-run") + "/last.ckpt --data " +
                (root / "val").string() + " --out " + preds.string()).exit_code, 0);
  const auto dirs = scenario_dirs(root / "val");
  ASSERT_GE(dirs.size(), 3u);
  auto renamed = jp::av2::Scenario::load(scenario_parquet(dirs[0])).value();
  renamed.scenario_id = "00000000-0000-4000-8000-000000000000";
  ASSERT_TRUE(jp::av2::write_scenario(renamed, scenario_parquet(dirs[0])));
  const auto r = run("eval --predictions " + preds.string() + " --data " + (root / "val").string() +
                     " --json " + (root / "m.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("left out " + dirs[0].filename().string() + ": "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("does not match the file name"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(jp::read_file_text(root / "m.json").value());
  EXPECT_EQ(j["coverage"]["scenarios_evaluated"].get<size_t>(), dirs.size() - 1);
  EXPECT_EQ(j["coverage"]["skipped"].size(), 1u);
  // Worlds count from 1 in what people read, as in the figures ("world 1" .. "world K").
  for (const auto& s : j["scenarios"]) {
    EXPECT_GE(s["best_world"].get<int>(), 1);
    EXPECT_LE(s["best_world"].get<int>(), j["num_worlds"].get<int>());
  }
  const auto strict = run("eval --predictions " + preds.string() + " --data " +
                          (root / "val").string() + " --strict");
  EXPECT_EQ(strict.exit_code, 1);
  EXPECT_EQ(lines(strict.err), 1) << strict.err;
}

// ---- 8. Checkpoints of every shape ---------------------------------------------------------

TEST_F(Workflows, ExportPtBuildsTheModelOfTheCheckpoint) {
  const fs::path out = path("export");
  const auto r = run("preprocess --data " + (fs::path(data()) / "val").string() + " --export-pt " +
                     out.string() + " --checkpoint " + path("base-run") + "/best.ckpt");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  size_t pts = 0;
  for (const auto& entry : fs::directory_iterator(out)) pts += entry.path().extension() == ".pt";
  EXPECT_EQ(pts, scenario_dirs(fs::path(data()) / "val").size());
}

// ---- 9. Threads ----------------------------------------------------------------------------

TEST_F(Workflows, ThreadDefaultIsOneAndDemoThreadsReachTraining) {
  const auto config_text = jp::read_file_text(fs::path(path("base-run")) / "config.yaml").value();
  EXPECT_NE(config_text.find("  threads: 1  #"), std::string::npos) << config_text;
  const fs::path demo = path("demo");
  const auto r = run("demo --out " + demo.string() + " --scenarios 12 --epochs 1 --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto demo_config = jp::read_file_text(demo / "run" / "config.yaml").value();
  EXPECT_NE(demo_config.find("  threads: 2  #"), std::string::npos) << demo_config;
}

// ---- 10. One way to count ------------------------------------------------------------------

TEST_F(Workflows, EpochsCountFromOneInFilesAndLogs) {
  const auto metrics = jp::read_file_text(fs::path(path("base-run")) / "metrics.jsonl").value();
  EXPECT_EQ(nlohmann::json::parse(metrics.substr(0, metrics.find('\n')))["epoch"].get<int>(), 1);
  const auto csv = jp::read_file_text(fs::path(path("base-run")) / "metrics.csv").value();
  const auto second_line = csv.substr(csv.find('\n') + 1);
  EXPECT_EQ(second_line.substr(0, 2), "1,") << csv;
}

// ---- 11. Commands that work from anywhere --------------------------------------------------

TEST_F(Workflows, PaperConfigurationsAreFoundFromAnyFolder) {
  const fs::path elsewhere = jp::testing::make_temp_dir("jp-elsewhere");
  // By name, as embedded in the binary; and the experiment's default configurations.
  const auto r = run_in(elsewhere, "train --config paper/multi_mlp --data " + data() + " --out " +
                                       (elsewhere / "run").string() + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto stored = jp::read_file_text(elsewhere / "run" / "config.yaml").value();
  EXPECT_NE(stored.find("decoder: multi_mlp"), std::string::npos);
  const auto exp = run_in(elsewhere, "experiment --models anchor_transformer --configs study "
                                     "--data " + data() + " --out " + (elsewhere / "exp").string() +
                                     " --timing-scenes 2");
  EXPECT_EQ(exp.exit_code, 1);
  EXPECT_NE(exp.err.find("timing scenes"), std::string::npos) << "configs found: " << exp.err;
  const auto unknown = run_in(elsewhere, "train --config paper/no_such_model --data " + data() +
                                             " --out " + (elsewhere / "run2").string());
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_NE(unknown.err.find("paper/multi_mlp.yaml"), std::string::npos) << unknown.err;
}

// ---- 12. Small things ----------------------------------------------------------------------

int dead_pid() {
  for (int pid = 4000000; pid > 1000; --pid) {
    if (::kill(pid, 0) != 0 && errno == ESRCH) return pid;
  }
  return 0;
}

TEST_F(Workflows, StaleTempFilesOfAKilledWriterAreRemovedAtTheNextStart) {
  const fs::path run_dir = path("stale-run");
  fs::create_directories(run_dir);
  const int pid = dead_pid();
  ASSERT_GT(pid, 0);
  const fs::path stale = run_dir / ("metrics.jsonl.tmp." + std::to_string(pid));
  const fs::path live = run_dir / ("metrics.csv.tmp." + std::to_string(::getpid()));
  ASSERT_TRUE(jp::write_file_atomic(stale, "partial"));
  ASSERT_TRUE(jp::write_file_atomic(live, "in use"));
  const auto r = run("train --config " + config() + " --data " + data() + " --out " +
                     run_dir.string() + kTiny);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live)) << "a live process's temp file stays";
}

TEST_F(Workflows, CtrlCDuringTrainingNamesTheLastGoodCheckpoint) {
  const fs::path run_dir = path("sigint-run");
  auto child = jp::testing::spawn_binary(
      JP_BINARY,
      {"--log-level", "warn", "train", "--config", config(), "--data", data(), "--out",
       run_dir.string(), "--set", "model.d_embed=16", "--set", "model.n_scene_layer=1", "--set",
       "model.n_scene_head=2", "--set", "run.batch_size=1", "--set", "run.epochs=1000", "--set",
       "data.max_val_scenes=1"},
      {}, path("sigint.out"), path("sigint.err"));
  // Wait for the first epoch's checkpoint, then Ctrl-C.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(run_dir / "last.ckpt") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(fs::exists(run_dir / "last.ckpt"));
  ::kill(child.pid, SIGINT);
  EXPECT_EQ(jp::testing::wait_for(child, 60), 130);
  const std::string err = jp::testing::read_text_file(path("sigint.err"));
  EXPECT_EQ(lines(err), 1) << err;
  EXPECT_NE(err.find("interrupted (SIGINT)"), std::string::npos) << err;
  EXPECT_NE(err.find("the last good checkpoint is " + (run_dir / "last.ckpt").string() +
                     " (after epoch "), std::string::npos) << err;
  EXPECT_NE(err.find("continue with --resume"), std::string::npos) << err;
}

// ---- 13. Docs that stand alone -------------------------------------------------------------

TEST(Docs, UserDocsCiteOnlyFilesOfTheRepository) {
  const fs::path root = jp::testing::source_dir();
  std::vector<fs::path> files = {root / "README.md", root / "BENCHMARKS.md", root / "RESULTS.md"};
  for (const auto& entry : fs::directory_iterator(root / "docs")) {
    if (entry.path().extension() == ".md") files.push_back(entry.path());
  }
  const std::regex link(R"(\]\(([^)#\s]+)(#[^)]*)?\))");
  for (const auto& file : files) {
    if (!fs::exists(file)) continue;
    std::string text = jp::read_file_text(file).value();
    EXPECT_EQ(text.find("../shared"), std::string::npos)
        << file.string() << " cites the private folder";
    // Nor the private folder's files by name: the repository has its own pages for them.
    for (const char* private_file : {"simpl-reference.md", "av2-format.md", "design.md",
                                     "timing.md"}) {
      EXPECT_EQ(text.find(private_file), std::string::npos)
          << file.string() << " cites " << private_file;
    }
    // Links outside code: fenced blocks and inline code spans hold code, not links.
    text = std::regex_replace(text, std::regex("```[^`]*```"), "");
    text = std::regex_replace(text, std::regex("`[^`\n]*`"), "");
    for (auto it = std::sregex_iterator(text.begin(), text.end(), link);
         it != std::sregex_iterator(); ++it) {
      const std::string target = (*it)[1];
      if (target.rfind("http", 0) == 0 || target.rfind("mailto:", 0) == 0) continue;
      EXPECT_TRUE(fs::exists(file.parent_path() / target))
          << file.string() << " links to " << target;
    }
  }
  for (const char* doc : {"simpl-spec.md", "av2-spec.md", "architecture.md"}) {
    EXPECT_TRUE(fs::exists(root / "docs" / doc)) << doc;
  }
}

}  // namespace
