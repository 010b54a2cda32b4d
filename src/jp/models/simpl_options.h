// Typed configuration of the SIMPL model (simpl-spec.md §2, AV2 config `get_net_cfg`).
#pragma once

#include <torch/arg.h>

#include <cstdint>
#include <string>

#include "jp/core/enum_names.h"
#include "jp/scene/feature_layout.h"

namespace jp::models {

// How the SFT layers (simpl-spec.md §2.5) evaluate the pair memory and the attention.
enum class FusionPath {
  // Literal reference: [edge ; x_j ; x_i] concatenation (N x N x 3D), nn.MultiheadAttention maths
  // with per-pair K/V projections. The oracle for the other paths; autograd works.
  kReference,
  // Exact factorisation (architecture.md §4): memory = W_e E + W_s x_j + W_t x_i without the concat,
  // W_k folded into the query, W_v applied after the weighted sum. Full-tensor ATen ops; autograd
  // works; dropout semantics identical to the reference in train mode.
  kFactorized,
  // kFactorized, but for CPU inference (no grad, eval) the N x N chain runs in cache-sized tiles
  // of receiver rows with fused row kernels, updating the edge tensor in place. Falls back to
  // kFactorized whenever gradients are needed, in train mode, or off the CPU. ActorNet, too,
  // runs its CPU inference kernels (channels-last GEMM convolutions; ATen otherwise). The default.
  kFused,
};

inline constexpr EnumName<FusionPath> kFusionPathNames[] = {{FusionPath::kReference, "reference"},
                                                            {FusionPath::kFactorized, "factorized"},
                                                            {FusionPath::kFused, "fused"}};
// Parses "reference" | "factorized" | "fused"; false when unknown.
bool parse_fusion_path(const std::string& text, FusionPath* path);
const char* to_string(FusionPath path);

struct SimplOptions {
  // Input widths, from the feature layout (header-only constants of jp/scene).
  TORCH_ARG(int64_t, actor_channels) = scene::kActorChannels;   // per-step actor features, 14
  TORCH_ARG(int64_t, actor_steps) = scene::kDefaultActorSteps;  // history steps t = 2..49, 48
  TORCH_ARG(int64_t, lane_channels) = scene::kLaneChannels;     // per-node lane features, 16
  TORCH_ARG(int64_t, lane_nodes) = scene::kDefaultLaneNodes;    // nodes per lane token, 10
  TORCH_ARG(int64_t, rpe_channels) = scene::kRpeChannels;       // RPE channels, 5

  // Encoder widths.
  TORCH_ARG(int64_t, d_actor) = 128;     // ActorNet output width
  TORCH_ARG(int64_t, n_fpn_scale) = 4;   // ActorNet FPN scales (widths 32, 64, 128, 256)
  TORCH_ARG(int64_t, d_lane) = 128;      // LaneNet width
  TORCH_ARG(int64_t, d_rpe) = 128;       // edge (RPE embedding) width
  TORCH_ARG(int64_t, d_embed) = 128;     // token width in the fusion transformer and decoder
  TORCH_ARG(int64_t, n_scene_layer) = 4; // SFT layers
  TORCH_ARG(int64_t, n_scene_head) = 8;  // attention heads
  TORCH_ARG(double, dropout) = 0.1;      // the four dropouts of each SFT layer (train mode only)
  TORCH_ARG(bool, update_edge) = true;   // edge update in every SFT layer but the last

  // Decoder (MLP, Bezier).
  TORCH_ARG(int64_t, num_modes) = 6;      // K
  TORCH_ARG(int64_t, pred_steps) = scene::kDefaultPredSteps;  // T, future steps at 10 Hz
  TORCH_ARG(int64_t, bezier_order) = 7;   // control points = order + 1
  TORCH_ARG(double, step_dt_s) = 0.1;     // velocity divisor is pred_steps * step_dt_s (§8B.3)

  // Implementation choices (no effect on the maths).
  TORCH_ARG(FusionPath, fusion_path) = FusionPath::kFused;
  // kFused: receiver rows per tile; 0 picks rows so that a tile of pair rows is ~256 KiB.
  TORCH_ARG(int64_t, fusion_tile_rows) = 0;

public:
  // Throws jp::ContractError naming the first bad field.
  void validate() const;
};

}  // namespace jp::models
