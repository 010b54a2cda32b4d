// Row kernels of the fused SFT inference path (design.md §4): each call streams over rows of
// width D (D % 16 == 0) that are already in cache and fuses what ATen would do in 3-5 passes.
// LayerNorm is the biased-variance LN of torch (y = (x - mean) * rsqrt(var + eps) * gamma + beta).
// Compiled for AVX-512 / AVX2 / baseline with runtime dispatch (GCC target_clones).
#pragma once

#include <cstdint>

namespace jp::models::kernels {

// Pair memory of one tile (simpl-reference §2.5 step 1, factorised): for r < rows, i < senders,
//   p[r, i, :] = relu(LN(p[r, i, :] + recv[r, :] + send[i, :]))
// p: [rows, senders, D] (the GEMM result E W_e^T), recv: [rows, D] (W_s x_j + b), send:
// [senders, D] (W_t x_i).
void memory_rows(float* p, const float* recv, const float* send, const float* gamma,
                 const float* beta, int64_t rows, int64_t senders, int64_t dim, float eps);

// Edge update (step 2) of `rows` pair rows, in place on e:
//   e[r, :] = LN_e(e[r, :] + relu(LN_g(g[r, :] + bias)))
// g: [rows, D] (the GEMM result memory W_pe^T), e: [rows, D].
void edge_update_rows(const float* g, const float* bias, const float* g_gamma,
                      const float* g_beta, float* e, const float* e_gamma, const float* e_beta,
                      int64_t rows, int64_t dim, float eps);

// Folded attention of one tile (step 3): for r < rows and the kHeads heads,
//   agg[r, h, :] = sum_i softmax_i(qk[r, h, :] . p[r, i, :]) p[r, i, :]
// in three passes over the tile's memory rows: the scores and their maximum, the softmax weights,
// and the weighted sums with the head accumulators in registers (one column block at a time).
// p: [rows, senders, D] (the memory after memory_rows), qk: [rows, kHeads, D] (W_k^T q / sqrt(hd)
// per head; the key bias adds a constant per head and cancels), agg: [rows, kHeads, D].
constexpr int64_t kAttentionHeads = 8;
void attention_rows(const float* p, const float* qk, float* agg, int64_t rows, int64_t senders,
                    int64_t dim);

// RPE embedding (proj_rpe_scene, §2.4): e[r, :] = relu(LN(W rpe[r, :] + bias)),
// rpe: [rows, C], weight_t: W^T [C, D] (contiguous), e: [rows, D].
void rpe_embed_rows(const float* rpe, const float* weight_t, const float* bias, const float* gamma,
                    const float* beta, float* e, int64_t rows, int64_t channels, int64_t dim,
                    float eps);

}  // namespace jp::models::kernels
