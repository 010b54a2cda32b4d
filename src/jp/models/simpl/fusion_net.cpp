#include "jp/models/simpl/fusion_net.h"

#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>

#include <algorithm>

#include "jp/core/check.h"
#include "jp/models/layers/mlp.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/parallel.h"

namespace jp::models {

SymmetricFusionTransformerImpl::SymmetricFusionTransformerImpl(const SimplOptions& options) {
  fusion_ = register_module("fusion", torch::nn::ModuleList());
  for (int64_t idx = 0; idx < options.n_scene_layer(); ++idx) {
    const bool update_edge = idx + 1 < options.n_scene_layer() && options.update_edge();
    SftLayer layer(SftLayerOptions(options.d_embed(), options.d_rpe())
                       .d_ffn(2 * options.d_embed())
                       .n_head(options.n_scene_head())
                       .dropout(options.dropout())
                       .update_edge(update_edge));
    fusion_->push_back(layer);
    layers_.push_back(layer);
  }
}

bool SymmetricFusionTransformerImpl::fused_applicable(const torch::Tensor& node,
                                                      const torch::Tensor& edge) const {
  return std::all_of(layers_.begin(), layers_.end(),
                     [&](const SftLayer& layer) { return layer->fused_applicable(node, edge); });
}

FusionNetImpl::FusionNetImpl(const SimplOptions& options)
    : options_(options), path_(options.fusion_path()) {
  proj_actor = register_module("proj_actor", make_mlp({options.d_actor(), options.d_embed()}));
  proj_lane = register_module("proj_lane", make_mlp({options.d_lane(), options.d_embed()}));
  proj_rpe_scene =
      register_module("proj_rpe_scene", make_mlp({options.rpe_channels(), options.d_rpe()}));
  fuse_scene = register_module("fuse_scene", SymmetricFusionTransformer(options));
}

torch::Tensor embed_rpe_receiver_major(torch::nn::Sequential& proj, const torch::Tensor& rpe,
                                       FusionPath path) {
  const auto* lin = proj->size() == 3 ? proj[0]->as<torch::nn::Linear>() : nullptr;
  const auto* ln = proj->size() == 3 ? proj[1]->as<torch::nn::LayerNorm>() : nullptr;
  if (path == FusionPath::kFused && lin != nullptr && ln != nullptr) {
    if (torch::GradMode::is_enabled()) {
      RpeEmbeddingWeights w{lin->weight, lin->bias, ln->weight, ln->bias, ln->options.eps()};
      if (rpe_embedding_train_applies(rpe, w)) return rpe_embedding_train(rpe, w);
    } else if (rpe.dim() == 3 && rpe.device().is_cpu() && rpe.scalar_type() == torch::kFloat &&
               lin->weight.scalar_type() == torch::kFloat && lin->weight.device().is_cpu() &&
               lin->weight.size(1) == rpe.size(0) && lin->weight.size(0) % 16 == 0 &&
               lin->weight.size(0) <= 1024 && lin->bias.defined() && ln->weight.defined() &&
               ln->bias.defined()) {
      // Inference (the CVAE, whose stacks share E, computes it before them): rows shared out
      // over torch's threads, each row independent of the split.
      const auto in = rpe.permute({2, 1, 0}).contiguous();  // [N(j), N(i), C]
      const int64_t rows = in.size(0) * in.size(1), channels = in.size(2);
      const int64_t dim = lin->weight.size(0);
      auto out = torch::empty({in.size(0), in.size(1), dim}, rpe.options());
      const auto weight_t = lin->weight.t().contiguous();  // [C, D]
      const auto bias = lin->bias.contiguous(), gamma = ln->weight.contiguous(),
                 beta = ln->bias.contiguous();
      const auto eps = static_cast<float>(ln->options.eps());
      parallel_for(0, rows, 1024, [&](int64_t begin, int64_t end) {
        kernels::rpe_embed_rows(in.data_ptr<float>() + begin * channels, weight_t.data_ptr<float>(),
                                bias.data_ptr<float>(), gamma.data_ptr<float>(),
                                beta.data_ptr<float>(), out.data_ptr<float>() + begin * dim,
                                end - begin, channels, dim, eps);
      });
      return out;
    }
  }
  // The reference embeds rpe.permute(1, 2, 0) (E[i, j] from rpe[:, i, j]); receiver-major is the
  // transpose, i.e. rpe.permute(2, 1, 0).
  return proj->forward(rpe.permute({2, 1, 0}));
}

torch::Tensor FusionNetImpl::embed_rpe(const torch::Tensor& rpe) {
  return embed_rpe_receiver_major(proj_rpe_scene, rpe, path_);
}

torch::Tensor FusionNetImpl::fuse_scene_tokens(const torch::Tensor& tokens,
                                               const torch::Tensor& rpe, int64_t num_actors,
                                               bool need_lanes) {
  const int64_t n = tokens.size(0);
  JP_CHECK(rpe.dim() == 3 && rpe.size(0) == options_.rpe_channels() && rpe.size(1) == n &&
               rpe.size(2) == n,
           "FusionNet: rpe must be [", options_.rpe_channels(), ", ", n, ", ", n, "], got ",
           rpe.sizes());
  const int64_t layers = fuse_scene->num_layers();
  const bool trim = !need_lanes && path_ != FusionPath::kReference && num_actors < n;
  // Rows needed per layer when only the actors leave the last layer: the last layer computes
  // actor receivers only and no edges (nothing reads the edge after the stack), so the layer
  // before it needs updated edges for actor rows only.
  auto rows_for = [&](int64_t idx) {
    SftRows rows;
    if (!trim) return rows;
    if (idx == layers - 1) {
      rows.receivers = num_actors;
      rows.edge_receivers = 0;
    }
    if (idx == layers - 2) rows.edge_receivers = num_actors;
    return rows;
  };

  if (path_ == FusionPath::kFused && fuse_scene->fused_applicable(tokens, rpe)) {
    // In-cache tiles; the edge buffer is built by the first layer and updated in place.
    torch::NoGradGuard no_grad;
    auto* lin = proj_rpe_scene[0]->as<torch::nn::Linear>();
    auto* ln = proj_rpe_scene[1]->as<torch::nn::LayerNorm>();
    const EdgeEmbedding embed{rpe.permute({2, 1, 0}).contiguous(), lin->weight, lin->bias,
                              ln->weight, ln->bias};
    auto edge = torch::empty({n, n, options_.d_rpe()}, tokens.options());
    auto x = tokens.contiguous();
    for (int64_t idx = 0; idx < layers; ++idx) {
      x = fuse_scene->layer(idx)->forward_fused_inplace(
          x, edge, rows_for(idx), options_.fusion_tile_rows(), idx == 0 ? &embed : nullptr);
    }
    return x;
  }

  auto edge = embed_rpe(rpe);
  auto x = tokens;
  const FusionPath path = path_;
  for (int64_t idx = 0; idx < layers; ++idx) {
    auto out = fuse_scene->layer(idx)->forward(x, edge, path, rows_for(idx));
    x = out.node;
    edge = out.edge;
  }
  return x;
}

FusionOutput FusionNetImpl::forward(const torch::Tensor& actors, const torch::Tensor& lanes,
                                    const std::vector<torch::Tensor>& rpe,
                                    const std::vector<int64_t>& num_actors,
                                    const std::vector<int64_t>& num_lanes, bool need_lanes) {
  JP_CHECK(rpe.size() == num_actors.size() && rpe.size() == num_lanes.size(),
           "FusionNet: per-scene rpe/num_actors/num_lanes differ in length");
  auto actor_tokens = mlp_forward(proj_actor, actors);
  auto lane_tokens = mlp_forward(proj_lane, lanes);
  std::vector<torch::Tensor> actors_out;
  std::vector<torch::Tensor> lanes_out;
  int64_t actor_offset = 0;
  int64_t lane_offset = 0;
  for (size_t b = 0; b < rpe.size(); ++b) {
    const int64_t na = num_actors[b];
    const int64_t nl = num_lanes[b];
    JP_CHECK(na >= 1, "FusionNet: scene ", b, " has no actors");
    auto tokens = torch::cat(
        {actor_tokens.narrow(0, actor_offset, na), lane_tokens.narrow(0, lane_offset, nl)}, 0);
    auto out = fuse_scene_tokens(tokens, rpe[b], na, need_lanes);
    actors_out.push_back(out.narrow(0, 0, na));
    if (need_lanes) lanes_out.push_back(out.narrow(0, na, nl));
    actor_offset += na;
    lane_offset += nl;
  }
  JP_CHECK(actor_offset == actors.size(0) && lane_offset == lanes.size(0),
           "FusionNet: num_actors/num_lanes do not add up to the token rows (", actor_offset, "/",
           actors.size(0), ", ", lane_offset, "/", lanes.size(0), ")");
  FusionOutput result;
  result.actors = actors_out.size() == 1 ? actors_out[0] : torch::cat(actors_out, 0);
  if (need_lanes) result.lanes = lanes_out.size() == 1 ? lanes_out[0] : torch::cat(lanes_out, 0);
  return result;
}

}  // namespace jp::models
