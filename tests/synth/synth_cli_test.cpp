// `jointpred synth` and `jointpred demo` as a user runs them: the AV2 tree, the summary line,
// same bytes for a seed whatever --threads, one-line errors for bad options, and `inspect` on
// the generated tree reporting nothing skipped.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/core/dir_lock.h"
#include "support/shared_dir.h"

#ifndef JP_BINARY
#error "JP_BINARY must name the jointpred executable"
#endif

namespace {

namespace fs = std::filesystem;

struct Result {
  int status = -1;
  std::string out;
  std::string err;
};

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

Result run(const std::string& args) {
  static const fs::path dir = jp::testing::make_temp_dir("jp-synth-cli-io");
  const fs::path err = dir / "stderr.txt";
  Result result;
  const std::string command = std::string(JP_BINARY) + " " + args + " 2>" + err.string();
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), &pclose);
  if (!pipe) return result;
  char buffer[4096];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe.get())) > 0) result.out.append(buffer, n);
  const int status = pclose(pipe.release());
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.err = slurp(err);
  return result;
}

std::map<std::string, std::string> read_tree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    // The data set, not the writer's lock file (core/dir_lock.h).
    if (entry.is_regular_file() && entry.path().filename() != jp::kDirLockName)
      files[fs::relative(entry.path(), root).generic_string()] = slurp(entry.path());
  }
  return files;
}

int count_lines(const std::string& text) {
  int lines = 0;
  for (char c : text) lines += c == '\n';
  return lines;
}

TEST(SynthCli, WritesTheAv2TreeDeterministically) {
  const fs::path root = jp::testing::make_temp_dir("jp-synth-cli");
  const Result a = run("synth --out " + (root / "a").string() +
                       " --scenarios 10 --seed 4 --splits train=0.6,val=0.2,test=0.2 --quiet");
  ASSERT_EQ(a.status, 0) << a.err;
  EXPECT_EQ(a.out.rfind("synth: wrote 10 scenarios to ", 0), 0u) << a.out;
  EXPECT_EQ(count_lines(a.out), 1) << a.out;
  const Result b =
      run("synth --out " + (root / "b").string() +
          " --scenarios 10 --seed 4 --splits train=0.6,val=0.2,test=0.2 --threads 3 --quiet");
  ASSERT_EQ(b.status, 0) << b.err;
  const auto files = read_tree(root / "a");
  EXPECT_TRUE(files == read_tree(root / "b"));
  int parquet = 0, json = 0;
  EXPECT_EQ(files.count("synth.json"), 1u);  // the data set's manifest
  for (const auto& [path, contents] : files) {
    const fs::path p(path);
    if (path == "synth.json") continue;
    const std::string split = p.begin()->string();
    EXPECT_TRUE(split == "train" || split == "val" || split == "test") << path;
    const std::string id = p.parent_path().filename().string();
    parquet += p.filename() == "scenario_" + id + ".parquet";
    json += p.filename() == "log_map_archive_" + id + ".json";
  }
  EXPECT_EQ(parquet, 10);
  EXPECT_EQ(json, 10);
  const auto index = jp::av2::discover_dataset(root / "a");
  ASSERT_TRUE(index) << index.error();
  EXPECT_TRUE(index->skipped.empty());
  int test_split = 0;
  for (const auto& s : index->scenarios) test_split += s.split == "test";
  EXPECT_EQ(test_split, 2);

  const Result inspect = run("inspect " + (root / "a").string());
  ASSERT_EQ(inspect.status, 0) << inspect.err;
  EXPECT_NE(inspect.out.find("total: 10 scenarios"), std::string::npos) << inspect.out;
  EXPECT_NE(inspect.out.find("; 0 skipped"), std::string::npos) << inspect.out;
}

TEST(SynthCli, BadOptionsGiveOneErrorLine) {
  const fs::path root = jp::testing::make_temp_dir("jp-synth-cli-bad");
  const std::string out = " --out " + (root / "x").string();
  const std::vector<std::string> cases = {"synth --scenarios 3",
                                          "synth" + out + " --scenarios 0",
                                          "synth" + out + " --scenarios ten",
                                          "synth" + out + " --seed -3",
                                          "synth" + out + " --threads 0",
                                          "synth" + out + " --splits train=0.7",
                                          "synth" + out + " --splits train=0.5,holdout=0.5",
                                          "synth" + out + " --layouts roundabout",
                                          "synth" + out + " --preset rush_hour",
                                          "synth" + out + " --preset interaction --layouts straight",
                                          "demo" + out + " --scenarios 0"};
  for (const std::string& args : cases) {
    SCOPED_TRACE(args);
    const Result r = run(args);
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_EQ(r.err.rfind("jointpred: ", 0), 0u) << r.err;
  }
  EXPECT_FALSE(fs::exists(root / "x"));
}

TEST(SynthCli, AFolderHoldingAnotherDataSetIsRefused) {
  const fs::path root = jp::testing::make_temp_dir("jp-synth-cli-other");
  const std::string out = " --out " + (root / "a").string();
  ASSERT_EQ(run("synth" + out + " --scenarios 6 --seed 3 --quiet").status, 0);
  const auto before = read_tree(root / "a");
  for (const std::string& args : {"synth" + out + " --scenarios 4 --seed 3 --quiet",
                                 "synth" + out + " --scenarios 6 --seed 3 --preset interaction"}) {
    SCOPED_TRACE(args);
    const Result r = run(args);
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("holds another synthetic data set (6 scenarios, seed 3"), std::string::npos)
        << r.err;
  }
  EXPECT_TRUE(read_tree(root / "a") == before);
  // The same command again is allowed: it writes the same bytes.
  ASSERT_EQ(run("synth" + out + " --scenarios 6 --seed 3 --quiet").status, 0);
  EXPECT_TRUE(read_tree(root / "a") == before);
}

TEST(SynthCli, DemoGeneratesAndInspects) {
  const fs::path root = jp::testing::make_temp_dir("jp-synth-demo");
  const Result r = run("demo --out " + root.string() + " --scenarios 8");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("8 scenarios loaded, 0 skipped"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("demo finished"), std::string::npos) << r.out;
  const auto index = jp::av2::discover_dataset(root / "data");
  ASSERT_TRUE(index) << index.error();
  EXPECT_EQ(index->scenarios.size(), 8u);
}

}  // namespace
