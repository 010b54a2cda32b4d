// Row kernels of the fused SFT inference path (architecture.md §4): each call streams over rows of
// width D (D % 16 == 0) that are already in cache and fuses what ATen would do in 3-5 passes.
// LayerNorm is the biased-variance LN of torch (y = (x - mean) * rsqrt(var + eps) * gamma + beta).
// Compiled for AVX-512 / AVX2 / baseline with runtime dispatch (GCC target_clones).
#pragma once

#include <cstdint>
#include <vector>

namespace jp::models::kernels {

// The instruction set a GEMM kernel below runs with. best_isa() is the widest this CPU (and OS)
// supports; tests run every supported one. Independent of OpenBLAS's own kernel choice.
// kAvx512Bf16 is a precision, not only an instruction set: the AVX-512 kernels with the GEMMs'
// inputs (A and the packed B) rounded to bfloat16 and their products summed in fp32 by the
// AVX512-BF16 dot-product instruction, twice the fp32 FMA's multiply-adds per instruction; every
// epilogue (bias, LayerNorm, attention) stays fp32. Results differ from fp32 by bfloat16's
// rounding (8 significant bits): never chosen by best_isa(), only asked for (inference only:
// gemm_tn_acc refuses it). Supported where the CPU has AVX-512 and AVX512-BF16.
enum class KernelIsa { kGeneric, kAvx2, kAvx512, kAvx512Bf16 };
KernelIsa best_isa();
bool isa_supported(KernelIsa isa);
const char* isa_name(KernelIsa isa);

// The right-hand side of a GEMM, B [K, N] with N % 16 == 0, packed once into the column panels the
// kernels of one ISA read (panel width 32 for AVX-512, 16 for AVX2, 8 otherwise; K-major within a
// panel): 64 KiB for a 128 x 128 weight. kAvx512Bf16: panels of 32, each float-sized word holding
// the bfloat16 pair (B[2i][j], B[2i+1][j]) (an odd K's last pair padded with 0): half the size. Inference packs once (layers/packed_linear.h); the
// training path packs per step, as its weights change at every step.
struct PackedB {
  std::vector<float> data;
  int64_t k = 0;
  int64_t n = 0;
  KernelIsa isa = KernelIsa::kGeneric;
};
// B = W^T for a Linear weight W [N, K] whose rows are `ldw` floats apart (a column slice of a
// wider weight works: W = w + offset, ldw = the full row length).
PackedB pack_linear_weight(const float* w, int64_t n, int64_t k, int64_t ldw,
                           KernelIsa isa = best_isa());

// B [K, N] given row-major (rows ldb floats apart), packed as pack_linear_weight packs W^T: the
// same PackedB for B = W^T, without the transposed read.
PackedB pack_matrix(const float* b, int64_t k, int64_t n, int64_t ldb, KernelIsa isa = best_isa());

// C [M, N] = A [M, K] B (+ bias [N] on every row when bias is not null), A and C row-major and
// contiguous (lda = K, ldc = N); M may be anything >= 0. Single-threaded: callers split M.
void gemm(const float* a, int64_t m, const PackedB& b, float* c, const float* bias = nullptr);

// C [M, N] += A^T B for A [K, M] and B [K, N], row-major with rows lda and ldb floats apart,
// read in place (no packing); C contiguous (ldc = N), N % 16 == 0. The weight gradients of the SFT
// training path: sums over pair rows p of d_y[p]^T x[p]. Single-threaded.
void gemm_tn_acc(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t m,
                 int64_t n, int64_t k, KernelIsa isa = best_isa());

// Pair memory and edge update of one tile (simpl-spec §2.5 steps 1 and 2, factorised), fused
// per block of pair rows so that each block's GEMM output is normalised while it is in L1. Pair
// row t = r * senders + i (receiver r of the tile, sender i):
//   mem[t, :] = relu(LN_m(edge[t, :] W_e^T + recv[r, :] + send[i, :]))
// and, for t < edge_pairs, in place on edge:
//   edge[t, :] = LN_e(edge[t, :] + relu(LN_g(mem[t, :] W_pe^T + bias)))
// edge: [rows * senders, D_e], mem: [rows * senders, D] (out), recv: [rows, D] (W_s x_j + b),
// send: [senders, D] (W_t x_i); w_mem packs W_e (K = D_e, N = D), w_edge packs W_pe (K = D,
// N = D_e, only read when edge_pairs > 0). Both packings must be for the same ISA.
struct MemoryEdgeTile {
  float* edge = nullptr;
  float* mem = nullptr;
  const float* recv = nullptr;
  const float* send = nullptr;
  const float* mem_gamma = nullptr;
  const float* mem_beta = nullptr;
  const PackedB* w_mem = nullptr;
  int64_t rows = 0;
  int64_t senders = 0;
  int64_t edge_pairs = 0;
  const PackedB* w_edge = nullptr;
  const float* edge_bias = nullptr;
  const float* g_gamma = nullptr;
  const float* g_beta = nullptr;
  const float* e_gamma = nullptr;
  const float* e_beta = nullptr;
  float eps = 1e-5f;
  // When not null: edge[t, :] W_e^T for the tile's pairs, [rows * senders, D], computed once for
  // several calls on the same edge rows (the CVAE decoder's copies); the memory GEMM is skipped.
  const float* edge_projection = nullptr;
};
void memory_edge_rows(const MemoryEdgeTile& tile);

// Folded attention of one tile (step 3): for r < rows and the kHeads heads,
//   agg[r, h, :] = sum_i softmax_i(qk[r, h, :] . p[r, i, :]) p[r, i, :]
// in three passes over the tile's memory rows: the scores and their maximum, the softmax weights,
// and the weighted sums with the head accumulators in registers (one column block at a time).
// p: [rows, senders, D] (the memory after memory_rows), qk: [rows, kHeads, D] (W_k^T q / sqrt(hd)
// per head; the key bias adds a constant per head and cancels), agg: [rows, kHeads, D].
// With `lse` not null, also lse[r, h] = log sum_i exp(qk[r, h, :] . p[r, i, :]), [rows, kHeads]:
// what merge_attention_rows needs to combine the attention over two disjoint sets of senders.
constexpr int64_t kAttentionHeads = 8;
void attention_rows(const float* p, const float* qk, float* agg, int64_t rows, int64_t senders,
                    int64_t dim, float* lse = nullptr);

// The attention over senders A and B from the attention over A (agg, lse) and over B (agg_b,
// lse_b), all as attention_rows writes them: in place on agg (and lse),
//   agg = (e^lse agg + e^lse_b agg_b) / (e^lse + e^lse_b),  lse = log(e^lse + e^lse_b).
// agg, agg_b: [rows, kHeads, dim]; lse, lse_b: [rows, kHeads].
void merge_attention_rows(float* agg, float* lse, const float* agg_b, const float* lse_b,
                          int64_t rows, int64_t dim);

// LayerNorm over each row of x [rows, dim], in place: x = (x - mean) rstd gamma + beta, then
// max(x, 0) when relu (make_mlp's LayerNorm -> ReLU after a Linear layer, mlp_forward).
void layer_norm_rows(float* x, int64_t rows, int64_t dim, const float* gamma, const float* beta,
                     float eps, bool relu);

// RPE embedding (proj_rpe_scene, §2.4): e[r, :] = relu(LN(W rpe[r, :] + bias)),
// rpe: [rows, C], weight_t: W^T [C, D] (contiguous), e: [rows, D].
void rpe_embed_rows(const float* rpe, const float* weight_t, const float* bias, const float* gamma,
                    const float* beta, float* e, int64_t rows, int64_t channels, int64_t dim,
                    float eps);

}  // namespace jp::models::kernels
