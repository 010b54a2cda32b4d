// Golden tests against the SIMPL reference (../shared/golden): parameter names/shapes/order,
// loading the reference's own checkpoint, and the eval-mode outputs and intermediates on every
// shared scenario, for all three fusion paths.
#include <gtest/gtest.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "jp/models/decoders/mlp_decoder.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/serialize/checkpoint.h"
#include "model_test_util.h"
#include "support/shared_dir.h"

namespace jp::models {
namespace {

using testing::max_abs_diff;

struct ParamRow {
  std::string name;
  std::vector<int64_t> shape;
  double sum = 0;
};

std::vector<ParamRow> read_params_tsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  std::vector<ParamRow> rows;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string index, name, shape, dtype, numel, sha, sum;
    std::getline(fields, index, '\t');
    std::getline(fields, name, '\t');
    std::getline(fields, shape, '\t');
    std::getline(fields, dtype, '\t');
    std::getline(fields, numel, '\t');
    std::getline(fields, sha, '\t');
    std::getline(fields, sum, '\t');
    ParamRow row;
    row.name = name;
    std::istringstream dims(shape);
    std::string dim;
    while (std::getline(dims, dim, 'x')) row.shape.push_back(std::stoll(dim));
    row.sum = std::stod(sum);
    rows.push_back(row);
  }
  return rows;
}

std::filesystem::path golden_dir() { return *jp::testing::shared_dir() / "golden"; }

class SimplGoldenTest : public ::testing::Test {
 protected:
  void SetUp() override {
    JP_REQUIRE_SHARED();
    if (!model_) {
      torch::manual_seed(0);
      model_ = std::make_unique<SimplModel>();
      const auto status = serialize::load_reference_checkpoint(
          golden_dir() / "simpl_av2_random_seed0.ckpt", **model_);
      ASSERT_TRUE(status) << status.message();
      (*model_)->prepare_inference();
    }
  }
  static SimplModel& model() { return *model_; }

  struct Scene {
    std::string id;
    std::map<std::string, torch::Tensor> golden;
    data::SceneBatch batch;
  };
  static std::vector<Scene> scenes() {
    std::vector<Scene> out;
    for (const auto& dir : jp::testing::shared_scenario_dirs()) {
      Scene scene;
      scene.id = dir.filename().string();
      const auto path = golden_dir() / "scenes" / (scene.id + ".pt");
      EXPECT_TRUE(std::filesystem::exists(path)) << path;
      if (!std::filesystem::exists(path)) continue;
      scene.golden = jp::testing::load_tensor_dict(path);
      const auto& actors = scene.golden.at("ACTORS");
      const auto& lanes = scene.golden.at("LANES");
      scene.batch.actors = actors;
      scene.batch.lanes = lanes;
      scene.batch.rpe = {scene.golden.at("RPE")};
      scene.batch.num_actors = {actors.size(0)};
      scene.batch.num_lanes = {lanes.size(0)};
      out.push_back(std::move(scene));
    }
    return out;
  }

 private:
  static std::unique_ptr<SimplModel> model_;
};
std::unique_ptr<SimplModel> SimplGoldenTest::model_;

TEST_F(SimplGoldenTest, ParameterNamesShapesAndOrderMatchParamsTsv) {
  const auto rows = read_params_tsv(golden_dir() / "params.tsv");
  ASSERT_EQ(rows.size(), 240u);
  SimplModel fresh;
  const auto params = fresh->named_parameters();
  ASSERT_EQ(params.size(), rows.size());
  for (size_t idx = 0; idx < rows.size(); ++idx) {
    EXPECT_EQ(params[idx].key(), rows[idx].name) << idx;
    EXPECT_EQ(params[idx].value().sizes().vec(), rows[idx].shape) << rows[idx].name;
  }
  EXPECT_TRUE(fresh->named_buffers().is_empty());
  EXPECT_EQ(serialize::module_state_dict(*fresh).size(), 240u);
}

TEST_F(SimplGoldenTest, LoadedParametersMatchParamsTsvSums) {
  const auto rows = read_params_tsv(golden_dir() / "params.tsv");
  const auto params = model()->named_parameters();
  ASSERT_EQ(params.size(), rows.size());
  for (size_t idx = 0; idx < rows.size(); ++idx) {
    const double sum = params[idx].value().to(torch::kFloat64).sum().item<double>();
    EXPECT_NEAR(sum, rows[idx].sum, 1e-9 * std::max(1.0, std::abs(rows[idx].sum)))
        << rows[idx].name;
  }
  // The plain-dict copy of the checkpoint holds bit-identical tensors, and so does what
  // LibTorch's own torch::pickle_load reads from it.
  auto plain = serialize::read_state_dict_file(golden_dir() / "simpl_av2_random_seed0.plain.pt");
  ASSERT_TRUE(plain) << plain.error();
  ASSERT_EQ(plain->size(), 240u);
  std::ifstream file(golden_dir() / "simpl_av2_random_seed0.plain.pt", std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  const auto by_torch = torch::pickle_load(bytes).toGenericDict();
  for (size_t idx = 0; idx < plain->size(); ++idx) {
    const auto& [name, tensor] = (*plain)[idx];
    EXPECT_EQ(name, rows[idx].name);
    EXPECT_TRUE(torch::equal(tensor, params[idx].value())) << name;
    EXPECT_TRUE(torch::equal(tensor, by_torch.at(name).toTensor())) << name;
  }
}

TEST_F(SimplGoldenTest, BezierMatricesMatchReference) {
  auto& decoder = dynamic_cast<MlpDecoderImpl&>(*model()->pred_net);
  const auto like = torch::zeros({1});
  for (const auto& scene : scenes()) {
    const double dt = max_abs_diff(decoder.position_basis(like), scene.golden.at("bezier_mat_T"));
    const double dtp =
        max_abs_diff(decoder.derivative_basis(like), scene.golden.at("bezier_mat_Tp"));
    std::printf("bezier %s: |T - ref| = %.3g, |Tp - ref| = %.3g\n", scene.id.c_str(), dt, dtp);
    EXPECT_LT(dt, 1e-7);
    EXPECT_LT(dtp, 1e-6);
    break;  // identical in every scene file
  }
}

TEST_F(SimplGoldenTest, OutputsMatchReferenceOnEveryScenario) {
  const auto all = scenes();
  ASSERT_FALSE(all.empty());
  for (const auto& scene : all) {
    for (auto path : {FusionPath::kReference, FusionPath::kFactorized, FusionPath::kFused}) {
      torch::NoGradGuard no_grad;
      model()->set_fusion_path(path);
      const auto out = model()->forward(scene.batch);
      const double e_cls = max_abs_diff(out.probs, scene.golden.at("out_cls"));
      const double e_reg = max_abs_diff(out.trajectories, scene.golden.at("out_reg"));
      const double e_vel = max_abs_diff(out.velocities, scene.golden.at("out_vel"));
      const double e_par = max_abs_diff(out.control_points, scene.golden.at("out_param"));
      std::printf("golden %s N_a=%3ld N_l=%3ld %-10s cls %.2e reg %.2e vel %.2e param %.2e\n",
                  scene.id.substr(0, 8).c_str(), static_cast<long>(scene.batch.num_actors[0]),
                  static_cast<long>(scene.batch.num_lanes[0]), to_string(path), e_cls, e_reg, e_vel,
                  e_par);
      EXPECT_LT(e_cls, 1e-4) << scene.id << " " << to_string(path);
      EXPECT_LT(e_reg, 1e-4) << scene.id << " " << to_string(path);
      EXPECT_LT(e_vel, 1e-4) << scene.id << " " << to_string(path);
      EXPECT_LT(e_par, 1e-4) << scene.id << " " << to_string(path);
      // The focal agent's post_process outputs are row 0.
      EXPECT_LT(max_abs_diff(out.trajectories[0], scene.golden.at("post_traj_pred")[0]), 1e-4);
      EXPECT_LT(max_abs_diff(out.probs[0], scene.golden.at("post_prob_pred")[0]), 1e-4);
    }
  }
}

TEST_F(SimplGoldenTest, IntermediatesMatchReference) {
  torch::NoGradGuard no_grad;
  auto& m = model();
  auto& fusion = m->fusion_net;
  for (const auto& scene : scenes()) {
    SCOPED_TRACE(scene.id);
    const auto& g = scene.golden;
    const int64_t na = scene.batch.num_actors[0];
    auto check = [&](const std::string& key, const torch::Tensor& ours, double tol) {
      const double err = max_abs_diff(ours, g.at(key));
      std::printf("mid %s %-32s %.2e\n", scene.id.substr(0, 8).c_str(), key.c_str(), err);
      EXPECT_LT(err, tol) << key;
    };
    const auto actors = m->actor_net(scene.batch.actors);
    const auto lanes = m->lane_net(scene.batch.lanes);
    check("mid_actor_net_out", actors, 1e-4);
    check("mid_lane_net_out", lanes, 1e-4);
    const auto pa = fusion->proj_actor->forward(actors);
    const auto pl = fusion->proj_lane->forward(lanes);
    check("mid_fusion_proj_actor_out", pa, 1e-4);
    check("mid_fusion_proj_lane_out", pl, 1e-4);
    auto edge = fusion->embed_rpe(scene.batch.rpe[0]);  // receiver-major
    // rows01 = the reference's E[i, j] for senders i in {0, 1}.
    check("mid_fusion_rpe_embed_rows01", edge.transpose(0, 1).narrow(0, 0, 2), 1e-5);
    // Without grad mode the fused path embeds with the inference row kernel (the CVAE's shared
    // E); the same numbers as ATen's modules.
    const auto fused_edge =
        embed_rpe_receiver_major(fusion->proj_rpe_scene, scene.batch.rpe[0], FusionPath::kFused);
    const auto aten_edge = embed_rpe_receiver_major(fusion->proj_rpe_scene, scene.batch.rpe[0],
                                                    FusionPath::kFactorized);
    check("mid_fusion_rpe_embed_rows01", fused_edge.transpose(0, 1).narrow(0, 0, 2), 1e-5);
    EXPECT_LT(max_abs_diff(fused_edge, aten_edge), 1e-5);
    auto x = torch::cat({pa, pl}, 0);
    auto x_fact = x;
    auto edge_fact = edge;
    for (int64_t k = 0; k < fusion->fuse_scene->num_layers(); ++k) {
      auto& layer = fusion->fuse_scene->layer(k);
      const std::string prefix = "mid_sft" + std::to_string(k) + "_";
      check(prefix + "memory_rows01",
            layer->memory_reference(x, edge).transpose(0, 1).narrow(0, 0, 2), 1e-4);
      auto out = layer->forward_reference(x, edge);
      auto fact = layer->forward_factorized(x_fact, edge_fact);
      check(prefix + "node_out", out.node, 1e-4);
      check(prefix + "node_out", fact.node, 1e-4);
      if (layer->options().update_edge()) {
        check(prefix + "edge_out_rows01", out.edge.transpose(0, 1).narrow(0, 0, 2), 1e-4);
        check(prefix + "edge_out_rows01", fact.edge.transpose(0, 1).narrow(0, 0, 2), 1e-4);
      }
      x = out.node;
      edge = out.edge;
      x_fact = fact.node;
      edge_fact = fact.edge;
    }
    check("mid_fusion_actors_out", x.narrow(0, 0, na), 1e-4);
    check("mid_fusion_lanes_out", x.narrow(0, na, x.size(0) - na), 1e-4);
    auto& decoder = dynamic_cast<MlpDecoderImpl&>(*m->pred_net);
    check("mid_decoder_multihead_proj_out", decoder.multihead_proj->forward(x.narrow(0, 0, na)),
          1e-4);
  }
}

TEST_F(SimplGoldenTest, BatchOfAllScenariosEqualsPerScene) {
  const auto all = scenes();
  data::SceneBatch batch;
  std::vector<torch::Tensor> actors, lanes;
  for (const auto& scene : all) {
    actors.push_back(scene.batch.actors);
    lanes.push_back(scene.batch.lanes);
    batch.rpe.push_back(scene.batch.rpe[0]);
    batch.num_actors.push_back(scene.batch.num_actors[0]);
    batch.num_lanes.push_back(scene.batch.num_lanes[0]);
  }
  batch.actors = torch::cat(actors);
  batch.lanes = torch::cat(lanes);
  torch::NoGradGuard no_grad;
  model()->set_fusion_path(FusionPath::kFused);
  const auto out = model()->forward(batch);
  for (size_t b = 0; b < all.size(); ++b) {
    const auto one = out.scene(static_cast<int64_t>(b));
    EXPECT_LT(max_abs_diff(one.trajectories, all[b].golden.at("out_reg")), 1e-4) << all[b].id;
    EXPECT_LT(max_abs_diff(one.probs, all[b].golden.at("out_cls")), 1e-4) << all[b].id;
  }
}

// PredictorOptions::precision "bf16" (kernels::KernelIsa::kAvx512Bf16, skipped without
// AVX512-BF16): the GEMMs' inputs rounded to bfloat16 move the reference's outputs by bfloat16's
// rounding only, and the same model back on fp32 packs is exact again.
TEST_F(SimplGoldenTest, Bf16KernelsStayWithinBfloat16RoundingOfTheReference) {
  if (!kernels::isa_supported(kernels::KernelIsa::kAvx512Bf16)) {
    GTEST_SKIP() << "this CPU has no AVX512-BF16";
  }
  const auto all = scenes();
  ASSERT_FALSE(all.empty());
  model()->set_fusion_path(FusionPath::kFused);
  model()->prepare_inference(kernels::KernelIsa::kAvx512Bf16);
  double worst_reg = 0, worst_cls = 0;
  for (const auto& scene : all) {
    torch::NoGradGuard no_grad;
    const auto out = model()->forward(scene.batch);
    const auto& reg = scene.golden.at("out_reg");
    // Relative to the trajectories' scale (metres from the actor's origin).
    const double e_reg = max_abs_diff(out.trajectories, reg) / reg.abs().max().item<double>();
    const double e_cls = max_abs_diff(out.probs, scene.golden.at("out_cls"));
    std::printf("bf16 %s N_a=%3ld N_l=%3ld reg %.2e (relative) cls %.2e\n",
                scene.id.substr(0, 8).c_str(), static_cast<long>(scene.batch.num_actors[0]),
                static_cast<long>(scene.batch.num_lanes[0]), e_reg, e_cls);
    worst_reg = std::max(worst_reg, e_reg);
    worst_cls = std::max(worst_cls, e_cls);
    EXPECT_TRUE(torch::isfinite(out.trajectories).all().item<bool>());
  }
  model()->prepare_inference();
  // Measured: 0.9-1.7 % of the trajectories' scale, probabilities within 3e-3 (8 scenes).
  EXPECT_LT(worst_reg, 5e-2);
  EXPECT_LT(worst_cls, 1e-2);
  // Not exact: the rounding is there (a bf16 pack that fell back to fp32 would give < 1e-5).
  EXPECT_GT(worst_reg, 1e-5);
  torch::NoGradGuard no_grad;
  const auto again = model()->forward(all.front().batch);
  EXPECT_LT(max_abs_diff(again.trajectories, all.front().golden.at("out_reg")), 1e-4);
}

// On a GPU (skipped without one): every path on CUDA tensors (the fused CPU kernels fall back to
// the ATen maths) gives the reference's outputs and the CPU's to 1e-4; JP_CUDA_DEVICE picks the
// device (default cuda:0). scripts/gpu-check runs it.
TEST_F(SimplGoldenTest, CudaOutputsEqualTheCpusAndTheReference) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device (this LibTorch or machine)";
  const char* env = std::getenv("JP_CUDA_DEVICE");
  const torch::Device cuda(env != nullptr && *env != '\0' ? env : "cuda:0");
  SimplModel gpu;
  {
    torch::NoGradGuard no_grad;
    const auto params = model()->named_parameters();
    auto target = gpu->named_parameters();
    for (const auto& p : params) target[p.key()].copy_(p.value());
  }
  gpu->eval();
  gpu->to(cuda);
  const auto all = scenes();
  ASSERT_FALSE(all.empty());
  for (const auto& scene : all) {
    torch::NoGradGuard no_grad;
    model()->set_fusion_path(FusionPath::kFused);
    const auto cpu_out = model()->forward(scene.batch);
    for (auto path : {FusionPath::kReference, FusionPath::kFactorized, FusionPath::kFused}) {
      gpu->set_fusion_path(path);
      const auto out = gpu->forward(scene.batch.to(cuda));
      const auto reg = out.trajectories.cpu(), cls = out.probs.cpu();
      std::printf("cuda %s %-10s reg vs cpu %.2e, vs reference %.2e\n",
                  scene.id.substr(0, 8).c_str(), to_string(path),
                  max_abs_diff(reg, cpu_out.trajectories),
                  max_abs_diff(reg, scene.golden.at("out_reg")));
      EXPECT_LT(max_abs_diff(reg, cpu_out.trajectories), 1e-4)
          << scene.id << " " << to_string(path);
      EXPECT_LT(max_abs_diff(cls, cpu_out.probs), 1e-4) << scene.id << " " << to_string(path);
      EXPECT_LT(max_abs_diff(reg, scene.golden.at("out_reg")), 1e-4) << scene.id;
      EXPECT_LT(max_abs_diff(cls, scene.golden.at("out_cls")), 1e-4) << scene.id;
    }
  }
}

}  // namespace
}  // namespace jp::models
