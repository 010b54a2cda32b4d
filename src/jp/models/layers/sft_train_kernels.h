// Row kernels of the SFT training path (layers/sft_train.h): the LayerNorm / ReLU chains of the
// pair memory and the edge update, forward (keeping the normalised rows and 1 / std that the
// backward needs) and backward (LayerNorm backward fused with the ReLU masks and the weight-
// gradient sums). Rows are D floats, D % 16 == 0, D <= 1024; pair row t = r * senders + i.
// LayerNorm is torch's: y = (x - mean) * rstd * gamma + beta, rstd = 1 / sqrt(var + eps) with the
// biased variance; its backward, for g = dy * gamma,
//   dx = rstd * (g - mean(g) - xhat * mean(g * xhat)).
// Compiled for AVX-512 / AVX2 / baseline with runtime dispatch (GCC target_clones).
#pragma once

#include <cstdint>

namespace jp::models::kernels {

// x[t] = pre[t] + recv[r] + send[i]; xhat[t] = LN-normalised x[t], rstd[t];
// mem[t] = relu(gamma * xhat[t] + beta). pre, xhat, mem: [rows * senders, dim] (mem may be pre).
void sft_memory_forward(const float* pre, const float* recv, const float* send, const float* gamma,
                        const float* beta, float* xhat, float* rstd, float* mem, int64_t rows,
                        int64_t senders, int64_t dim, float eps);

// mem[t] = relu(gamma * xhat[t] + beta) for `pairs` rows.
void sft_memory_recompute(const float* xhat, const float* gamma, const float* beta, float* mem,
                          int64_t pairs, int64_t dim);

// Edge update of `pairs` rows: g holds mem W_pe^T + b. xhat_g, rstd_g: LN_g of g;
// out = LN_e(edge + relu(g_gamma * xhat_g + g_beta)) (out may be g).
void sft_edge_forward(const float* g, const float* edge, const float* g_gamma, const float* g_beta,
                      const float* e_gamma, const float* e_beta, float* xhat_g, float* rstd_g,
                      float* out, int64_t pairs, int64_t dim, float eps);

// Backward of sft_edge_forward for `pairs` rows, from d_out: d_edge (the residual's gradient),
// d_g (the gradient of g), the LayerNorm parameter gradients and (acc_bias) the sum of the d_g
// rows, i.e. the gradient of the bias in g, added to the acc_* rows [dim].
void sft_edge_backward(const float* d_out, const float* edge, const float* xhat_g,
                       const float* rstd_g, const float* g_gamma, const float* g_beta,
                       const float* e_gamma, const float* e_beta, float* d_edge, float* d_g,
                       float* acc_g_gamma, float* acc_g_beta, float* acc_e_gamma, float* acc_e_beta,
                       float* acc_bias, int64_t pairs, int64_t dim, float eps);

// Backward of sft_memory_forward: d_mem [rows * senders, dim] plus, on its first extra_pairs rows,
// d_extra (may be null) is the gradient of mem; d_pre (may be d_mem) gets the gradient of x,
// acc_gamma / acc_beta [dim] the LayerNorm parameter gradients, d_recv [rows, dim] and
// d_send [senders, dim] the sums of d_pre over senders and over receivers (added to).
void sft_memory_backward(const float* d_mem, const float* d_extra, int64_t extra_pairs,
                         const float* xhat, const float* rstd, const float* gamma,
                         const float* beta, float* d_pre, float* acc_gamma, float* acc_beta,
                         float* d_recv, float* d_send, int64_t rows, int64_t senders, int64_t dim);

// The RPE embedding (proj_rpe_scene = Linear -> LN -> ReLU) of `rows` pair rows:
//   x = rpe[t] W^T + bias (weight_t = W^T [channels, dim]); xhat[t], rstd[t] its LN;
//   e[t] = relu(gamma * xhat[t] + beta).
void sft_rpe_embed_forward(const float* rpe, const float* weight_t, const float* bias,
                           const float* gamma, const float* beta, float* xhat, float* rstd,
                           float* e, int64_t rows, int64_t channels, int64_t dim, float eps);

// Its backward from d_e: d_x [rows, dim] (the Linear output's gradient, may be d_e), and the sums
// acc_gamma, acc_beta, acc_bias [dim] (acc_bias: of the d_x rows) added to.
void sft_rpe_embed_backward(const float* d_e, const float* xhat, const float* rstd,
                            const float* gamma, const float* beta, float* d_x, float* acc_gamma,
                            float* acc_beta, float* acc_bias, int64_t rows, int64_t dim);

// The folded attention of `rows` receivers with eight heads (kAttentionHeads), receiver r's memory
// rows mem[r * senders .. (r + 1) * senders) [dim each], its head-folded query qk[r] [8, dim]:
//   p[r, i, h] = softmax_i(qk[r, h] . mem[r, i]),  a = p * mask (mask [rows, senders, 8],
//   sender-major; null: no dropout),  agg[r, h] = sum_i a[r, i, h] mem[r, i],
//   weight_sum[r, h] = sum_i a[r, i, h] (written when not null).
void sft_attention_forward(const float* mem, const float* qk, const float* mask, float* agg,
                           float* weight_sum, int64_t rows, int64_t senders, int64_t dim);

// Its backward from d_agg [rows, 8, dim] and d_weight_sum [rows, 8] (may be null): d_mem
// [rows * senders, dim] and d_qk [rows, 8, dim] are written (not added to).
void sft_attention_backward(const float* mem, const float* qk, const float* mask,
                            const float* d_agg, const float* d_weight_sum, float* d_mem,
                            float* d_qk, int64_t rows, int64_t senders, int64_t dim);

}  // namespace jp::models::kernels
