// The stages' one-way order, enforced: a file under src/jp/<stage>/ includes headers of its own
// stage and of stages below it only, and the torch-free stages include no LibTorch header. The
// order is the pipeline's (docs/architecture.md §1):
//   core < io < av2 < synth, scene < eval < joint, render < data < models, serialize < losses
//   < train, predict < experiment < cli
// Stages of the same rank (synth and scene, joint and render, models and serialize, train and
// predict) do not include each other: inference never depends on the trainer. The CLI's
// inference commands include no train/ header either (only train, demo and experiment do), and
// serialize/format/ (the checkpoint reader the fuzzer links) is torch-free.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <string>

#include "support/shared_dir.h"

namespace {

namespace fs = std::filesystem;

const std::map<std::string, int>& ranks() {
  static const std::map<std::string, int> r = {
      {"core", 0},   {"io", 1},     {"av2", 2},   {"synth", 3},   {"scene", 3},
      {"eval", 4},   {"joint", 5},  {"render", 5}, {"data", 6},   {"models", 7},
      {"serialize", 7}, {"losses", 8}, {"train", 9}, {"predict", 9}, {"experiment", 10},
      {"cli", 11}};
  return r;
}

const std::set<std::string> kTorchFree = {"core", "io", "av2", "synth", "scene", "eval", "joint",
                                          "render"};
// Torch-free folders inside torch stages.
const std::set<std::string> kTorchFreeFolders = {"serialize/format"};
// The CLI commands that train (cli/commands/<name>.cpp); the others are inference commands.
const std::set<std::string> kTrainingCommands = {"train.cpp", "demo.cpp", "experiment.cpp"};

struct Violation {
  std::string where;
  std::string what;
};

std::vector<Violation> scan(const fs::path& src) {
  std::vector<Violation> out;
  const std::regex project_include(R"(^\s*#\s*include\s*"jp/([a-z0-9_]+)/)");
  const std::regex torch_include(R"(^\s*#\s*include\s*<(torch|ATen|c10)/)");
  for (const auto& stage_dir : fs::directory_iterator(src)) {
    if (!stage_dir.is_directory()) continue;
    const std::string stage = stage_dir.path().filename().string();
    const auto rank = ranks().find(stage);
    if (rank == ranks().end()) {
      out.push_back({stage_dir.path().string(), "a stage the order does not know (add it)"});
      continue;
    }
    for (const auto& entry : fs::recursive_directory_iterator(stage_dir.path())) {
      const auto ext = entry.path().extension();
      if (!entry.is_regular_file() || (ext != ".h" && ext != ".cpp")) continue;
      const std::string folder = fs::relative(entry.path().parent_path(), src).generic_string();
      const bool torch_free = kTorchFree.count(stage) > 0 || kTorchFreeFolders.count(folder) > 0;
      std::ifstream in(entry.path());
      int line_no = 0;
      for (std::string line; std::getline(in, line);) {
        ++line_no;
        const std::string where = entry.path().string() + ":" + std::to_string(line_no);
        std::smatch m;
        if (std::regex_search(line, m, project_include)) {
          const std::string target = m[1];
          if (target == stage) continue;
          if (stage == "cli" && target == "train" && folder == "cli/commands" &&
              !kTrainingCommands.count(entry.path().filename().string())) {
            out.push_back({where, "the inference command " + entry.path().filename().string() +
                                      " includes train"});
          }
          const auto target_rank = ranks().find(target);
          if (target_rank == ranks().end()) {
            out.push_back({where, "includes unknown stage '" + target + "'"});
          } else if (target_rank->second >= rank->second) {
            out.push_back({where, stage + " includes " + target + ", which is not below it"});
          }
        } else if (torch_free && std::regex_search(line, torch_include)) {
          out.push_back({where, (kTorchFree.count(stage) ? stage : folder) +
                                    " is torch-free but includes a LibTorch header"});
        }
      }
    }
  }
  return out;
}

TEST(Layering, EveryStageIncludesOnlyStagesBelowIt) {
  const auto violations = scan(jp::testing::source_dir() / "src" / "jp");
  for (const auto& v : violations) ADD_FAILURE() << v.where << ": " << v.what;
  EXPECT_TRUE(violations.empty());
}

// The scan itself catches what it must: an upward include and a torch include in a torch-free
// stage, in a tree made for the purpose.
TEST(Layering, TheScanFindsUpwardAndTorchIncludes) {
  const fs::path root = jp::testing::make_temp_dir("jp-layering");
  fs::create_directories(root / "io");
  fs::create_directories(root / "eval");
  fs::create_directories(root / "train");
  fs::create_directories(root / "serialize" / "format");
  std::ofstream(root / "io" / "a.cpp") << "#include \"jp/io/a.h\"\n#include \"jp/av2/scenario.h\"\n";
  std::ofstream(root / "eval" / "b.h") << "#include <torch/torch.h>\n#include \"jp/av2/types.h\"\n";
  std::ofstream(root / "train" / "c.cpp") << "#include <torch/torch.h>\n#include \"jp/models/m.h\"\n";
  std::ofstream(root / "serialize" / "d.cpp") << "#include <torch/types.h>\n";
  std::ofstream(root / "serialize" / "format" / "e.cpp") << "#include <c10/core/ScalarType.h>\n";
  std::ofstream(root / "serialize" / "f.cpp") << "#include \"jp/models/model_config.h\"\n";
  fs::create_directories(root / "predict");
  fs::create_directories(root / "cli" / "commands");
  std::ofstream(root / "predict" / "g.cpp") << "#include \"jp/train/train_config.h\"\n";
  std::ofstream(root / "cli" / "commands" / "eval.cpp") << "#include \"jp/train/checkpoint.h\"\n";
  std::ofstream(root / "cli" / "commands" / "train.cpp") << "#include \"jp/train/trainer.h\"\n";
  const auto violations = scan(root);
  ASSERT_EQ(violations.size(), 6u);
  std::set<std::string> whats;
  for (const auto& v : violations) whats.insert(v.what);
  EXPECT_TRUE(whats.count("io includes av2, which is not below it"));
  EXPECT_TRUE(whats.count("eval is torch-free but includes a LibTorch header"));
  EXPECT_TRUE(whats.count("serialize/format is torch-free but includes a LibTorch header"));
  EXPECT_TRUE(whats.count("serialize includes models, which is not below it"));
  EXPECT_TRUE(whats.count("predict includes train, which is not below it"));
  EXPECT_TRUE(whats.count("the inference command eval.cpp includes train"));
}

}  // namespace
