// Partial warm starts (train --init-partial).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <string>

#include "jp/models/model_factory.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/serialize/checkpoint.h"
#include "jp/train/warm_start.h"

namespace jp::train {
namespace {

using serialize::module_state_dict;
using serialize::StateDict;

// Partial warm starts of the per-mode decoders from a SIMPL: every head's cls / reg MLPs are
// copies of SIMPL's shared ones, the proj layers and anchors stay fresh, the rest loads by name.
TEST(WarmStartTest, PerModeHeadsStartFromTheSharedDecoder) {
  models::ModelConfig simpl_spec;
  simpl_spec.d_embed = 16;
  simpl_spec.n_scene_layer = 1;
  simpl_spec.n_scene_head = 2;
  simpl_spec.num_modes = 3;
  simpl_spec.pred_steps = 10;
  simpl_spec.bezier_order = 3;
  torch::manual_seed(1);
  auto simpl = models::make_model(simpl_spec);
  const StateDict source = module_state_dict(*simpl);
  const auto value = [&](const std::string& name) {
    for (const auto& [n, t] : source) {
      if (n == name) return t;
    }
    ADD_FAILURE() << "no " << name;
    return torch::Tensor();
  };
  for (const auto decoder : {models::DecoderKind::kMultiMlp, models::DecoderKind::kAnchorTransformer}) {
    SCOPED_TRACE(models::to_string(decoder));
    models::ModelConfig spec = simpl_spec;
    spec.decoder = decoder;
    torch::manual_seed(2);
    auto model = models::make_model(spec);
    auto report = apply_warm_start(*model, source, /*partial=*/true, "simpl.ckpt");
    ASSERT_TRUE(report) << report.error();
    const std::string prefix =
        decoder == models::DecoderKind::kMultiMlp ? "pred_net.heads." : "pred_net.multi_mlp.heads.";
    int copies = 0;
    for (const auto& [name, tensor] : module_state_dict(*model)) {
      if (name.rfind(prefix, 0) == 0) {
        const std::string rest = name.substr(name.find('.', prefix.size()) + 1);  // cls.0.weight
        if (rest.rfind("cls.", 0) == 0 || rest.rfind("reg.", 0) == 0) {
          EXPECT_TRUE(torch::equal(tensor, value("pred_net." + rest))) << name;
          ++copies;
        } else {
          EXPECT_EQ(rest.rfind("proj.", 0), 0u) << name;  // fresh
        }
      } else if (name.rfind("pred_net.", 0) != 0) {
        EXPECT_TRUE(torch::equal(tensor, value(name))) << name;  // the encoder, by name
      }
    }
    EXPECT_GT(copies, 0);
    EXPECT_EQ(report->replicated, copies);
    EXPECT_NE(report->summary().find("per-mode heads copied from the shared decoder"),
              std::string::npos) << report->summary();
    // SIMPL's cls / reg were used; its multihead_proj was not.
    for (const auto& ignored : report->ignored) {
      EXPECT_EQ(ignored.find("pred_net.cls."), std::string::npos) << ignored;
      EXPECT_EQ(ignored.find("pred_net.reg."), std::string::npos) << ignored;
    }
  }
}

}  // namespace
}  // namespace jp::train
