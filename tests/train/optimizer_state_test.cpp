// A training checkpoint with its optimizer state: saved, loaded, and resumed bit-identically.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <string>

#include "jp/models/model_factory.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/serialize/checkpoint.h"
#include "jp/train/optimizer_state.h"
#include "support/shared_dir.h"

namespace jp::train {
namespace {

using serialize::load_checkpoint;
using serialize::load_state_dict;
using serialize::module_state_dict;
using serialize::save_checkpoint;
using serialize::TrainingCheckpoint;

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A small model keeps the optimizer test fast.
models::SimplModel small_model(uint64_t seed) {
  torch::manual_seed(seed);
  return models::SimplModel(models::SimplOptions()
                                .d_actor(32)
                                .d_lane(32)
                                .d_rpe(16)
                                .d_embed(32)
                                .n_scene_layer(2)
                                .n_scene_head(4)
                                .num_modes(2)
                                .pred_steps(10)
                                .bezier_order(3));
}

double train_step(models::SimplModel& model, torch::optim::Adam& adam, uint64_t seed) {
  torch::manual_seed(seed);
  data::SceneBatch batch;
  batch.actors = torch::randn({3, 14, 48});
  batch.lanes = torch::randn({4, 10, 16});
  batch.rpe = {torch::randn({5, 7, 7})};
  batch.num_actors = {3};
  batch.num_lanes = {4};
  adam.zero_grad();
  auto out = model->forward(batch);
  auto loss = out.trajectories.pow(2).mean() + out.probs.max().mean();
  loss.backward();
  adam.step();
  return loss.item<double>();
}

TEST(CheckpointTest, RoundTripRestoresModelOptimizerAndScheduleExactly) {
  auto model = small_model(3);
  model->train();
  torch::optim::Adam adam(model->parameters(),
                          torch::optim::AdamOptions(2e-3).betas({0.8, 0.99}).eps(1e-7));
  train_step(model, adam, 10);
  train_step(model, adam, 11);

  TrainingCheckpoint ckpt;
  ckpt.epoch = 7;
  ckpt.config_text = "model: simpl\nlr: 2e-3\n";
  ckpt.model = module_state_dict(*model);
  ckpt.optimizer = export_adam_state(adam);
  ckpt.lr_schedule = {"polyline", 6, {2e-3}};
  ASSERT_EQ(ckpt.optimizer.state.size(), model->parameters().size());
  EXPECT_EQ(ckpt.optimizer.state.at(0).step, 2);

  const auto dir = jp::testing::make_temp_dir("jp-ckpt");
  const auto path = dir / "epoch7.ckpt";
  ASSERT_TRUE(save_checkpoint(path, ckpt));
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename(), "epoch7.ckpt") << "temporary file left behind";
  }
  auto loaded = load_checkpoint(path);
  ASSERT_TRUE(loaded) << loaded.error();
  EXPECT_EQ(loaded->epoch, 7);
  EXPECT_EQ(loaded->config_text, ckpt.config_text);
  EXPECT_EQ(loaded->lr_schedule.name, "polyline");
  EXPECT_EQ(loaded->lr_schedule.last_epoch, 6);
  EXPECT_EQ(loaded->lr_schedule.last_lr, std::vector<double>{2e-3});
  ASSERT_EQ(loaded->model.size(), ckpt.model.size());
  for (size_t idx = 0; idx < ckpt.model.size(); ++idx) {
    EXPECT_EQ(loaded->model[idx].first, ckpt.model[idx].first);
    EXPECT_TRUE(torch::equal(loaded->model[idx].second, ckpt.model[idx].second));
  }
  ASSERT_EQ(loaded->optimizer.param_groups.size(), 1u);
  EXPECT_EQ(loaded->optimizer.param_groups[0].lr, 2e-3);
  EXPECT_EQ(loaded->optimizer.param_groups[0].beta1, 0.8);
  EXPECT_EQ(loaded->optimizer.param_groups[0].eps, 1e-7);
  for (const auto& [idx, ps] : ckpt.optimizer.state) {
    const auto& back = loaded->optimizer.state.at(idx);
    EXPECT_EQ(back.step, ps.step);
    EXPECT_TRUE(torch::equal(back.exp_avg, ps.exp_avg));
    EXPECT_TRUE(torch::equal(back.exp_avg_sq, ps.exp_avg_sq));
  }

  // Resume: a fresh model + optimizer restored from the file continue bit-identically.
  auto resumed = small_model(99);
  resumed->train();
  torch::optim::Adam resumed_adam(resumed->parameters(), torch::optim::AdamOptions(1.0));
  ASSERT_TRUE(load_state_dict(*resumed, loaded->model, path.string()));
  ASSERT_TRUE(import_adam_state(loaded->optimizer, resumed_adam, path.string()));
  const double loss_a = train_step(model, adam, 12);
  const double loss_b = train_step(resumed, resumed_adam, 12);
  EXPECT_EQ(loss_a, loss_b);
  const auto pa = model->parameters();
  const auto pb = resumed->parameters();
  for (size_t idx = 0; idx < pa.size(); ++idx) EXPECT_TRUE(torch::equal(pa[idx], pb[idx])) << idx;
}

TEST(CheckpointTest, OptimizerStateShapeMismatchIsRejected) {
  auto model = small_model(4);
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(1e-3));
  train_step(model, adam, 1);
  auto state = export_adam_state(adam);
  state.state.at(3).exp_avg = torch::zeros({1, 2, 3});
  torch::optim::Adam other(model->parameters(), torch::optim::AdamOptions(1e-3));
  const auto status = import_adam_state(state, other, "opt.ckpt");
  ASSERT_FALSE(status);
  EXPECT_TRUE(contains(status.message(), "opt.ckpt: state[3].exp_avg is [1, 2, 3]"))
      << status.message();
  state = export_adam_state(adam);
  state.param_groups[0].params.pop_back();
  EXPECT_FALSE(import_adam_state(state, other, "opt.ckpt"));
}

}  // namespace
}  // namespace jp::train
