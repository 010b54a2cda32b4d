// `jointpred export` through the binary: the SIMPL reference checkpoint format written back as
// the reference writes it (read again by our reader: every tensor and the Adam state equal), a
// non-reference model refused for it and exported as a state dict with its architecture, and bad
// input as one line. Python's own torch.load of the exports: tests/peers (torch_loads_exports).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "jp/serialize/checkpoint.h"
#include "support/run_binary.h"
#include "support/shared_dir.h"

namespace {

namespace fs = std::filesystem;
using jp::testing::RunResult;

RunResult run(const std::string& args) {
  return jp::testing::run_binary(JP_BINARY, "--log-level warn " + args);
}

bool same(const torch::Tensor& a, const torch::Tensor& b) {
  return a.scalar_type() == b.scalar_type() && a.sizes() == b.sizes() && torch::equal(a, b);
}

TEST(Export, TheReferenceCheckpointRoundTripsInItsOwnFormat) {
  JP_REQUIRE_SHARED();
  const fs::path golden = *jp::testing::shared_dir() / "golden" / "simpl_av2_random_seed0.ckpt";
  const fs::path dir = jp::testing::make_temp_dir("jp-export");
  const auto r = run("export --checkpoint " + golden.string() + " --format simpl-ckpt --out " +
                     (dir / "simpl.ckpt").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto original = jp::serialize::read_reference_checkpoint(golden);
  auto exported = jp::serialize::read_reference_checkpoint(dir / "simpl.ckpt");
  ASSERT_TRUE(original) << original.error();
  ASSERT_TRUE(exported) << exported.error();
  EXPECT_EQ(exported->epoch, original->epoch);
  ASSERT_EQ(exported->state_dict.size(), 240u);
  for (size_t i = 0; i < original->state_dict.size(); ++i) {
    EXPECT_EQ(exported->state_dict[i].first, original->state_dict[i].first);
    EXPECT_TRUE(same(exported->state_dict[i].second, original->state_dict[i].second)) << i;
  }
  ASSERT_EQ(exported->opt_state.state.size(), original->opt_state.state.size());
  for (const auto& [index, state] : original->opt_state.state) {
    const auto& got = exported->opt_state.state.at(index);
    EXPECT_EQ(got.step, state.step);
    EXPECT_TRUE(same(got.exp_avg, state.exp_avg)) << index;
    EXPECT_TRUE(same(got.exp_avg_sq, state.exp_avg_sq)) << index;
  }
  EXPECT_EQ(exported->opt_state.param_groups.at(0).lr, original->opt_state.param_groups.at(0).lr);
  EXPECT_EQ(exported->opt_state.param_groups.at(0).params,
            original->opt_state.param_groups.at(0).params);
}

TEST(Export, OtherModelsAreStateDictsWithTheirArchitectureAndBadInputIsOneLine) {
  const fs::path dir = jp::testing::make_temp_dir("jp-export-small");
  ASSERT_EQ(run("synth --out " + (dir / "data").string() +
                " --scenarios 8 --seed 5 --splits train=0.5,val=0.5 --quiet")
                .exit_code,
            0);
  const auto train = run("train --config paper/multi_mlp --data " + (dir / "data").string() +
                         " --out " + (dir / "run").string() +
                         " --threads 1 --set run.epochs=1 --set model.d_embed=16"
                         " --set model.n_scene_layer=1 --set model.n_scene_head=2"
                         " --set run.batch_size=4 --set data.max_train_scenes=4");
  ASSERT_EQ(train.exit_code, 0) << train.err;
  const std::string ckpt = (dir / "run" / "last.ckpt").string();
  // The reference's code cannot load a Multi-MLP: one line, nothing written.
  const auto refused = run("export --checkpoint " + ckpt + " --format simpl-ckpt --out " +
                           (dir / "x.ckpt").string());
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.err.find("not the SIMPL reference's architecture"), std::string::npos)
      << refused.err;
  EXPECT_NE(refused.err.find("use --format state-dict"), std::string::npos) << refused.err;
  EXPECT_EQ(jp::testing::count_lines(refused.err), 1) << refused.err;
  EXPECT_FALSE(fs::exists(dir / "x.ckpt"));
  // A state dict of every tensor, and a side file with the run's configuration and the shapes.
  const auto plain = run("export --checkpoint " + ckpt + " --format state-dict --out " +
                         (dir / "multi_mlp.pt").string());
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  auto state = jp::serialize::read_state_dict_file(dir / "multi_mlp.pt");
  auto checkpoint = jp::serialize::load_checkpoint(ckpt);
  ASSERT_TRUE(state) << state.error();
  ASSERT_TRUE(checkpoint) << checkpoint.error();
  ASSERT_EQ(state->size(), checkpoint->model.size());
  for (size_t i = 0; i < state->size(); ++i) {
    EXPECT_EQ((*state)[i].first, checkpoint->model[i].first);
    EXPECT_TRUE(same((*state)[i].second, checkpoint->model[i].second)) << i;
  }
  std::ifstream side_file(dir / "multi_mlp.pt.json");
  const auto side = nlohmann::json::parse(side_file);
  EXPECT_EQ(side["format"], "jointpred.state_dict");
  EXPECT_EQ(side["epoch"], 1);
  EXPECT_FALSE(side["reference_simpl_architecture"].get<bool>());
  EXPECT_NE(side["config"].get<std::string>().find("decoder: multi_mlp"), std::string::npos)
      << side["config"];
  ASSERT_EQ(side["tensors"].size(), state->size());
  EXPECT_EQ(side["tensors"][0]["name"], (*state)[0].first);
  EXPECT_EQ(side["tensors"][0]["shape"].get<std::vector<int64_t>>(),
            (*state)[0].second.sizes().vec());
  // Bad input.
  std::ofstream(dir / "junk.ckpt") << "not a checkpoint";
  for (const auto& [args, cause] :
       std::vector<std::pair<std::string, std::string>>{
           {"--checkpoint " + (dir / "missing.ckpt").string() + " --format state-dict", "no such file"},
           {"--checkpoint " + (dir / "junk.ckpt").string() + " --format state-dict",
            "not a jointpred checkpoint, a SIMPL checkpoint or a state dict"},
           {"--checkpoint " + ckpt + " --format onnx", "is not simpl-ckpt or state-dict"}}) {
    const auto bad = run("export " + args + " --out " + (dir / "bad.pt").string());
    EXPECT_NE(bad.exit_code, 0) << args;
    EXPECT_NE(bad.err.find(cause), std::string::npos) << bad.err;
    EXPECT_EQ(jp::testing::count_lines(bad.err), 1) << bad.err;
    EXPECT_FALSE(fs::exists(dir / "bad.pt")) << args;
  }
}

}  // namespace
