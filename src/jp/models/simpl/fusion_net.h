// FusionNet (simpl-spec.md §2.4, §2.6): token projections, RPE embedding and the Symmetric
// Fusion Transformer, run per scene over the tokens [actors ; lanes].
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <vector>

#include "jp/models/layers/sft_layer.h"
#include "jp/models/simpl_options.h"

namespace jp::models {

// `fuse_scene`: n_layer SftLayers in `fusion`; the last one does not update the edge.
class SymmetricFusionTransformerImpl : public torch::nn::Module {
 public:
  explicit SymmetricFusionTransformerImpl(const SimplOptions& options);

  int64_t num_layers() const { return static_cast<int64_t>(layers_.size()); }
  SftLayer& layer(int64_t idx) { return layers_.at(static_cast<size_t>(idx)); }
  // True when every layer can take the fused inference path for these inputs (prepared weights).
  bool fused_applicable(const torch::Tensor& node, const torch::Tensor& edge) const;

 private:
  torch::nn::ModuleList fusion_{nullptr};
  std::vector<SftLayer> layers_;
};
TORCH_MODULE(SymmetricFusionTransformer);

struct FusionOutput {
  torch::Tensor actors;  // [sum N_a, D] f32, fused actor tokens
  torch::Tensor lanes;   // [sum N_l, D] f32, fused lane tokens; undefined unless requested
};

// The receiver-major edge embedding E[j, i] = proj(rpe[:, i, j]) of one scene, [N, N, d_rpe], for
// proj = Linear -> LayerNorm -> ReLU (make_mlp). On kFused under autograd it is one fused autograd
// function (layers/sft_train.h); on kFused without grad mode on the CPU the fused inference
// path's row kernel (kernels::rpe_embed_rows, the same the first fused SFT layer runs in its
// tiles); else the module's ATen forward.
torch::Tensor embed_rpe_receiver_major(torch::nn::Sequential& proj, const torch::Tensor& rpe,
                                       FusionPath path);

class FusionNetImpl : public torch::nn::Module {
 public:
  explicit FusionNetImpl(const SimplOptions& options);

  // actors [sum N_a, d_actor], lanes [sum N_l, d_lane], rpe per scene [C, N, N] (actors first).
  // With need_lanes = false (the MLP decoder's case) the factorised paths skip the work whose only
  // consumers are the lane outputs of the last layer (exact: the actor outputs do not change).
  FusionOutput forward(const torch::Tensor& actors, const torch::Tensor& lanes,
                       const std::vector<torch::Tensor>& rpe,
                       const std::vector<int64_t>& num_actors,
                       const std::vector<int64_t>& num_lanes, bool need_lanes = false);

  // One scene: tokens [N, D] (already projected), rpe [C, N, N]; returns the last layer's node
  // outputs [R, D] with R = N, or R = num_actors when !need_lanes and the path allows it.
  torch::Tensor fuse_scene_tokens(const torch::Tensor& tokens, const torch::Tensor& rpe,
                                  int64_t num_actors, bool need_lanes);

  // Receiver-major edge embedding E[j, i] = proj_rpe_scene(rpe[:, i, j]): [N, N, d_rpe].
  torch::Tensor embed_rpe(const torch::Tensor& rpe);

  void set_path(FusionPath path) { path_ = path; }
  FusionPath path() const { return path_; }

  torch::nn::Sequential proj_actor{nullptr};
  torch::nn::Sequential proj_lane{nullptr};
  torch::nn::Sequential proj_rpe_scene{nullptr};
  SymmetricFusionTransformer fuse_scene{nullptr};

 private:
  SimplOptions options_;
  FusionPath path_;
};
TORCH_MODULE(FusionNet);

}  // namespace jp::models
