// The SIMPL reference checkpoint (golden/simpl_av2_random_seed0.ckpt of the reference data
// folder), read as the reference's save_ckpt wrote it; and loaded into a model and an Adam
// (the optimizer half is train/optimizer_state.h).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include "jp/models/simpl/simpl_model.h"
#include "jp/serialize/checkpoint.h"
#include "jp/train/optimizer_state.h"
#include "support/shared_dir.h"

namespace jp::serialize {
namespace {

std::filesystem::path ckpt_path() {
  return *jp::testing::shared_dir() / "golden" / "simpl_av2_random_seed0.ckpt";
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(ReferenceCheckpointTest, ReadsEpochStateDictAndAdamState) {
  JP_REQUIRE_SHARED();
  auto ckpt = read_reference_checkpoint(ckpt_path());
  ASSERT_TRUE(ckpt) << ckpt.error();
  EXPECT_EQ(ckpt->epoch, 0);
  ASSERT_EQ(ckpt->state_dict.size(), 240u);
  EXPECT_EQ(ckpt->state_dict.front().first, "actor_net.groups.0.0.conv1.weight");
  EXPECT_EQ(ckpt->state_dict.front().second.sizes(), (std::vector<int64_t>{32, 14, 3}));
  EXPECT_EQ(ckpt->state_dict.back().first, "pred_net.reg.6.bias");
  int64_t total = 0;
  for (const auto& [name, t] : ckpt->state_dict) {
    EXPECT_EQ(t.scalar_type(), torch::kFloat32) << name;
    total += t.numel();
  }
  EXPECT_EQ(total, 2646481);
  const auto& opt = ckpt->opt_state;
  ASSERT_EQ(opt.param_groups.size(), 1u);
  const auto& g = opt.param_groups[0];
  EXPECT_EQ(g.lr, 1e-4);
  EXPECT_EQ(g.beta1, 0.9);
  EXPECT_EQ(g.beta2, 0.999);
  EXPECT_EQ(g.eps, 1e-8);
  EXPECT_EQ(g.weight_decay, 0.0);
  EXPECT_FALSE(g.amsgrad);
  ASSERT_TRUE(g.initial_lr.has_value());
  EXPECT_EQ(*g.initial_lr, 1e-4);
  ASSERT_EQ(g.params.size(), 240u);
  for (int64_t idx = 0; idx < 240; ++idx) EXPECT_EQ(g.params[static_cast<size_t>(idx)], idx);
  EXPECT_TRUE(opt.state.empty());
}

TEST(ReferenceCheckpointTest, LoadsIntoModelAndOptimizer) {
  JP_REQUIRE_SHARED();
  models::SimplModel model;
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(0.5));
  const auto status = train::load_reference_checkpoint(ckpt_path(), *model, adam);
  ASSERT_TRUE(status) << status.message();
  const auto& options = static_cast<torch::optim::AdamOptions&>(adam.param_groups()[0].options());
  EXPECT_EQ(options.lr(), 1e-4);
  auto state = read_state_dict_file(ckpt_path());
  ASSERT_TRUE(state) << state.error();
  const auto params = model->named_parameters();
  for (size_t idx = 0; idx < state->size(); ++idx) {
    EXPECT_TRUE(torch::equal(params[idx].value(), (*state)[idx].second));
  }
}

TEST(ReferenceCheckpointTest, ArchitectureMismatchNamesTheKeys) {
  JP_REQUIRE_SHARED();
  models::SimplModel three_layers(models::SimplOptions().n_scene_layer(3));
  auto status = load_reference_checkpoint(ckpt_path(), *three_layers);
  ASSERT_FALSE(status);
  EXPECT_TRUE(contains(status.message(), "unexpected keys: fusion_net.fuse_scene.fusion.2.proj_edge"))
      << status.message();
  models::SimplModel five_modes(models::SimplOptions().num_modes(5));
  status = load_reference_checkpoint(ckpt_path(), *five_modes);
  ASSERT_FALSE(status);
  EXPECT_TRUE(contains(status.message(),
                       "shape mismatch: pred_net.multihead_proj.0.weight (file [384, 128], model "
                       "[320, 128])"))
      << status.message();
}

TEST(ReferenceCheckpointTest, TruncatedOrCorruptCopiesGiveErrors) {
  JP_REQUIRE_SHARED();
  std::ifstream in(ckpt_path(), std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1000u);
  const auto dir = jp::testing::make_temp_dir("jp-refckpt");
  const auto path = dir / "copy.ckpt";
  auto write = [&](const std::vector<char>& data) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
  };
  for (size_t len : {size_t{100}, bytes.size() / 4, bytes.size() / 2, bytes.size() - 30,
                     bytes.size() - 1}) {
    write(std::vector<char>(bytes.begin(), bytes.begin() + static_cast<long>(len)));
    auto result = read_reference_checkpoint(path);
    ASSERT_FALSE(result) << len;
    EXPECT_TRUE(contains(result.error(), path.string())) << result.error();
  }
  // Corrupt a tensor payload byte in place: the zip CRC check catches it.
  auto corrupt = bytes;
  corrupt[bytes.size() / 2] = static_cast<char>(corrupt[bytes.size() / 2] ^ 0x5a);
  write(corrupt);
  auto result = read_reference_checkpoint(path);
  ASSERT_FALSE(result);
  EXPECT_TRUE(contains(result.error(), path.string())) << result.error();
}

}  // namespace
}  // namespace jp::serialize
