// SIMPL relative positional encoding between all token pairs (simpl-spec.md §1.8, quirk
// 8A.5), computed in float32 the way the reference's torch code rounds it.
#pragma once

#include <span>

#include "jp/scene/feature_layout.h"

namespace jp::scene {

// ctrs_S, vecs_S: [N, 2] f32 token centres and heading vectors (actors then lanes), scene frame.
// out: [kRpeChannels, N, N] f32; row i = sender, column j = receiver, Δ = ctr_j - ctr_i:
//   0: (v_j . v_i) / (|v_j||v_i| + 1e-10)    1: (v_j x v_i) / (|v_j||v_i| + 1e-10)
//   2: (v_j . Δ) / (|v_j||Δ| + 1e-10)        3: (v_j x Δ) / (|v_j||Δ| + 1e-10)
//   4: |Δ| * 2 / 100 (not clipped)
// One pass over the pairs; no allocation besides N norms.
void compute_rpe(std::span<const float> ctrs_S, std::span<const float> vecs_S, float* out);

// The norm of a 2-vector as torch's float32 `norm(dim=-1)` kernel computes it.
float torch_norm2_f32(float x, float y);

}  // namespace jp::scene
