#include "jp/models/layers/sft_train_kernels.h"

#include <vector>

#include "jp/core/check.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/layers/vec8.h"

namespace jp::models::kernels {

namespace {

using namespace vec8;

void check_rows(int64_t dim, int64_t pairs) {
  JP_CHECK(dim > 0 && dim % 16 == 0 && dim <= 1024 && pairs >= 0,
           "SFT training kernels need D % 16 == 0 and D <= 1024, got D ", dim, ", ", pairs,
           " rows");
}

// out = (x - mean) * rstd (the normalised row); x may be out.
JP_INLINE void centre_scale(const float* x, float mean, float rstd, float* out, int nv) {
  const Vec mv = splat(mean), rv = splat(rstd);
  for (int k = 0; k < nv; ++k) store(out + k * kLanes, (load(x + k * kLanes) - mv) * rv);
}

// LayerNorm backward of one row from g = dy * gamma (already formed in g):
// dx = rstd * (g - mean(g) - xhat * mean(g * xhat)); dx may be g.
JP_INLINE void norm_backward(const float* g, const float* xhat, float rstd, float inv_dim,
                             float* dx, int nv) {
  Vec s1 = {}, s2 = {};
  for (int k = 0; k < nv; ++k) {
    const Vec gv = load(g + k * kLanes);
    s1 += gv;
    s2 += gv * load(xhat + k * kLanes);
  }
  const Vec m1 = splat(hsum(s1) * inv_dim), m2 = splat(hsum(s2) * inv_dim), rv = splat(rstd);
  for (int k = 0; k < nv; ++k) {
    store(dx + k * kLanes, rv * (load(g + k * kLanes) - m1 - load(xhat + k * kLanes) * m2));
  }
}

// out = relu(gamma * xhat + beta) for one row.
JP_INLINE void affine_relu(const float* xh, const float* gamma, const float* beta, float* out,
                           int nv) {
  for (int k = 0; k < nv; ++k) {
    store(out + k * kLanes,
          relu(load(xh + k * kLanes) * load(gamma + k * kLanes) + load(beta + k * kLanes)));
  }
}

// xh holds a row x: replaces it by its LayerNorm-normalised row, writes out = relu(gamma * xhat +
// beta) and returns 1 / std.
JP_INLINE float normalise_relu(float* xh, const float* gamma, const float* beta, float* out, int nv,
                               float inv_dim, float eps) {
  float mean = 0, sd = 0;
  moments(xh, nv, inv_dim, eps, &mean, &sd);
  centre_scale(xh, mean, sd, xh, nv);
  affine_relu(xh, gamma, beta, out, nv);
  return sd;
}

// Backward of y = relu(gamma * xhat + beta), xhat = LN-normalised x, for one row from the output
// gradient dv (+ extra when not null): the ReLU-masked gradient's sums into acc_gamma and
// acc_beta, and dx = the gradient of x (dx may be dv).
JP_INLINE void relu_norm_backward(const float* dv, const float* extra, const float* xh, float rstd,
                                  const float* gamma, const float* beta, float* dx,
                                  float* acc_gamma, float* acc_beta, int nv, float inv_dim) {
  for (int k = 0; k < nv; ++k) {
    const Vec x = load(xh + k * kLanes);
    const Vec gam = load(gamma + k * kLanes);
    Vec d = load(dv + k * kLanes);
    if (extra != nullptr) d += load(extra + k * kLanes);
    const Vec dy = x * gam + load(beta + k * kLanes) > 0.f ? d : Vec{};
    store(acc_gamma + k * kLanes, load(acc_gamma + k * kLanes) + dy * x);
    store(acc_beta + k * kLanes, load(acc_beta + k * kLanes) + dy);
    store(dx + k * kLanes, dy * gam);
  }
  norm_backward(dx, xh, rstd, inv_dim, dx, nv);
}

// Adds the row v to acc.
JP_INLINE void add_row(float* acc, const float* v, int nv) {
  for (int k = 0; k < nv; ++k)
    store(acc + k * kLanes, load(acc + k * kLanes) + load(v + k * kLanes));
}

// Softmax over senders of the head scores w[i * 8 + h] (one vector per sender), in place.
JP_INLINE void softmax_senders(float* w, int64_t senders) {
  Vec m = load(w);
  for (int64_t i = 1; i < senders; ++i) {
    const Vec s = load(w + i * kLanes);
    m = s > m ? s : m;
  }
  Vec l = {};
  for (int64_t i = 0; i < senders; ++i) {
    const Vec e = exp_nonpositive(load(w + i * kLanes) - m);
    store(w + i * kLanes, e);
    l += e;
  }
  const Vec inv = 1.f / l;
  for (int64_t i = 0; i < senders; ++i) store(w + i * kLanes, load(w + i * kLanes) * inv);
}

// out[h, :] = sum_i w[i * 8 + h] x[i, :] for the eight heads, one 8-float column block at a time
// with the head accumulators in registers.
template <int V>
JP_INLINE void weighted_rows(const float* w, const float* x, int64_t senders, int nv, int64_t dim,
                             float* out) {
  for (int k = 0; k < (V > 0 ? V : nv); ++k) {
    Vec a[kLanes] = {};
    const float* xk = x + k * kLanes;
    for (int64_t i = 0; i < senders; ++i) {
      const Vec xv = load(xk + i * dim);
      const float* wi = w + i * kLanes;
      for (int h = 0; h < kLanes; ++h) a[h] += splat(wi[h]) * xv;
    }
    for (int h = 0; h < kLanes; ++h) store(out + h * dim + k * kLanes, a[h]);
  }
}

template <int V>
JP_INLINE void attention_forward_impl(const float* mem, const float* qk, const float* mask,
                                      float* agg, float* weight_sum, int64_t rows, int64_t senders,
                                      int64_t dim, float* w) {
  const int nv = static_cast<int>(dim / kLanes);
  for (int64_t r = 0; r < rows; ++r) {
    const float* x = mem + r * senders * dim;
    const float* q = qk + r * kLanes * dim;
    for (int64_t i = 0; i < senders; ++i)
      store(w + i * kLanes, head_scores<V>(q, x + i * dim, nv, dim));
    softmax_senders(w, senders);
    if (mask != nullptr) {
      const float* mk = mask + r * senders * kLanes;
      Vec sum = {};
      for (int64_t i = 0; i < senders; ++i) {
        const Vec a = load(w + i * kLanes) * load(mk + i * kLanes);
        store(w + i * kLanes, a);
        sum += a;
      }
      if (weight_sum != nullptr) store(weight_sum + r * kLanes, sum);
    } else if (weight_sum != nullptr) {
      Vec sum = {};
      for (int64_t i = 0; i < senders; ++i) sum += load(w + i * kLanes);
      store(weight_sum + r * kLanes, sum);
    }
    weighted_rows<V>(w, x, senders, nv, dim, agg + r * kLanes * dim);
  }
}

// Per receiver: the probabilities p again, the gradient of the kept weights a = p * mask
// (d_a[i, h] = d_agg[h] . mem[i] + d_weight_sum[h]), the softmax backward
// d_s = p * (d_p - sum_i p d_p) with d_p = d_a * mask, then
//   d_mem[i] = sum_h a[i, h] d_agg[h] + d_s[i, h] qk[h],  d_qk[h] = sum_i d_s[i, h] mem[i].
template <int V>
JP_INLINE void attention_backward_impl(const float* mem, const float* qk, const float* mask,
                                       const float* d_agg, const float* d_weight_sum, float* d_mem,
                                       float* d_qk, int64_t rows, int64_t senders, int64_t dim,
                                       float* p, float* ds) {
  const int nv = static_cast<int>(dim / kLanes);
  for (int64_t r = 0; r < rows; ++r) {
    const float* x = mem + r * senders * dim;
    const float* q = qk + r * kLanes * dim;
    const float* dg = d_agg + r * kLanes * dim;
    const float* mk = mask != nullptr ? mask + r * senders * kLanes : nullptr;
    const Vec dws = d_weight_sum != nullptr ? load(d_weight_sum + r * kLanes) : Vec{};
    for (int64_t i = 0; i < senders; ++i) {
      store(p + i * kLanes, head_scores<V>(q, x + i * dim, nv, dim));
      store(ds + i * kLanes, head_scores<V>(dg, x + i * dim, nv, dim));
    }
    softmax_senders(p, senders);
    Vec c = {};
    for (int64_t i = 0; i < senders; ++i) {
      Vec dp = load(ds + i * kLanes) + dws;
      if (mk != nullptr) dp *= load(mk + i * kLanes);
      store(ds + i * kLanes, dp);
      c += load(p + i * kLanes) * dp;
    }
    for (int64_t i = 0; i < senders; ++i) {
      const Vec pv = load(p + i * kLanes);
      store(ds + i * kLanes, pv * (load(ds + i * kLanes) - c));
      if (mk != nullptr) store(p + i * kLanes, pv * load(mk + i * kLanes));  // now a = p * mask
    }
    float* dm = d_mem + r * senders * dim;
    for (int64_t i = 0; i < senders; ++i) {
      const float* a = p + i * kLanes;
      const float* s = ds + i * kLanes;
      float* out = dm + i * dim;
      for (int k = 0; k < (V > 0 ? V : nv); ++k) {
        Vec acc = {};
        for (int h = 0; h < kLanes; ++h) {
          acc += splat(a[h]) * load(dg + h * dim + k * kLanes) +
                 splat(s[h]) * load(q + h * dim + k * kLanes);
        }
        store(out + k * kLanes, acc);
      }
    }
    weighted_rows<V>(ds, x, senders, nv, dim, d_qk + r * kLanes * dim);
  }
}

// Scratch of 8 floats per sender and buffer, reused across calls of a thread.
float* scratch(int64_t floats) {
  thread_local std::vector<float> buf;
  if (static_cast<int64_t>(buf.size()) < floats) buf.resize(static_cast<size_t>(floats));
  return buf.data();
}

}  // namespace

JP_KERNEL_CLONES
void sft_memory_forward(const float* pre, const float* recv, const float* send, const float* gamma,
                        const float* beta, float* xhat, float* rstd, float* mem, int64_t rows,
                        int64_t senders, int64_t dim, float eps) {
  check_rows(dim, rows * senders);
  const int nv = static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  for (int64_t r = 0; r < rows; ++r) {
    const float* rv = recv + r * dim;
    for (int64_t i = 0; i < senders; ++i) {
      const int64_t t = r * senders + i;
      const float* p = pre + t * dim;
      const float* sv = send + i * dim;
      float* xh = xhat + t * dim;
      for (int k = 0; k < nv; ++k) {
        store(xh + k * kLanes,
              load(p + k * kLanes) + load(rv + k * kLanes) + load(sv + k * kLanes));
      }
      rstd[t] = normalise_relu(xh, gamma, beta, mem + t * dim, nv, inv_dim, eps);
    }
  }
}

JP_KERNEL_CLONES
void sft_memory_recompute(const float* xhat, const float* gamma, const float* beta, float* mem,
                          int64_t pairs, int64_t dim) {
  check_rows(dim, pairs);
  const int nv = static_cast<int>(dim / kLanes);
  for (int64_t t = 0; t < pairs; ++t) affine_relu(xhat + t * dim, gamma, beta, mem + t * dim, nv);
}

JP_KERNEL_CLONES
void sft_edge_forward(const float* g, const float* edge, const float* g_gamma, const float* g_beta,
                      const float* e_gamma, const float* e_beta, float* xhat_g, float* rstd_g,
                      float* out, int64_t pairs, int64_t dim, float eps) {
  check_rows(dim, pairs);
  const int nv = static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  for (int64_t t = 0; t < pairs; ++t) {
    const float* gr = g + t * dim;
    const float* er = edge + t * dim;
    float* xh = xhat_g + t * dim;
    float* o = out + t * dim;
    float mean = 0, sd = 0;
    moments(gr, nv, inv_dim, eps, &mean, &sd);
    rstd_g[t] = sd;
    centre_scale(gr, mean, sd, xh, nv);
    for (int k = 0; k < nv; ++k) {
      const Vec h =
          relu(load(xh + k * kLanes) * load(g_gamma + k * kLanes) + load(g_beta + k * kLanes));
      store(o + k * kLanes, load(er + k * kLanes) + h);
    }
    moments(o, nv, inv_dim, eps, &mean, &sd);
    const Vec mv = splat(mean), rv = splat(sd);
    for (int k = 0; k < nv; ++k) {
      store(o + k * kLanes, (load(o + k * kLanes) - mv) * rv * load(e_gamma + k * kLanes) +
                                load(e_beta + k * kLanes));
    }
  }
}

JP_KERNEL_CLONES
void sft_edge_backward(const float* d_out, const float* edge, const float* xhat_g,
                       const float* rstd_g, const float* g_gamma, const float* g_beta,
                       const float* e_gamma, const float* e_beta, float* d_edge, float* d_g,
                       float* acc_g_gamma, float* acc_g_beta, float* acc_e_gamma, float* acc_e_beta,
                       float* acc_bias, int64_t pairs, int64_t dim, float eps) {
  check_rows(dim, pairs);
  (void)e_beta;  // the output's shift does not enter its gradient
  const int nv = static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  float xhat_e[1024];
  for (int64_t t = 0; t < pairs; ++t) {
    const float* xg = xhat_g + t * dim;
    const float* er = edge + t * dim;
    const float* dout = d_out + t * dim;
    float* de = d_edge + t * dim;
    float* dg = d_g + t * dim;
    // The residual sum s = edge + relu(LN_g) and its normalised row, recomputed.
    for (int k = 0; k < nv; ++k) {
      const Vec h =
          relu(load(xg + k * kLanes) * load(g_gamma + k * kLanes) + load(g_beta + k * kLanes));
      store(xhat_e + k * kLanes, load(er + k * kLanes) + h);
    }
    float mean = 0, sd = 0;
    moments(xhat_e, nv, inv_dim, eps, &mean, &sd);
    centre_scale(xhat_e, mean, sd, xhat_e, nv);
    // LN_e: parameter gradients, then g = d_out * gamma_e into d_edge and its backward in place.
    for (int k = 0; k < nv; ++k) {
      const Vec dv = load(dout + k * kLanes);
      store(acc_e_gamma + k * kLanes,
            load(acc_e_gamma + k * kLanes) + dv * load(xhat_e + k * kLanes));
      store(acc_e_beta + k * kLanes, load(acc_e_beta + k * kLanes) + dv);
      store(de + k * kLanes, dv * load(e_gamma + k * kLanes));
    }
    norm_backward(de, xhat_e, sd, inv_dim, de, nv);
    // Through the ReLU into LN_g.
    relu_norm_backward(de, nullptr, xg, rstd_g[t], g_gamma, g_beta, dg, acc_g_gamma, acc_g_beta, nv,
                       inv_dim);
    add_row(acc_bias, dg, nv);
  }
}

JP_KERNEL_CLONES
void sft_memory_backward(const float* d_mem, const float* d_extra, int64_t extra_pairs,
                         const float* xhat, const float* rstd, const float* gamma,
                         const float* beta, float* d_pre, float* acc_gamma, float* acc_beta,
                         float* d_recv, float* d_send, int64_t rows, int64_t senders, int64_t dim) {
  check_rows(dim, rows * senders);
  const int nv = static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  for (int64_t r = 0; r < rows; ++r) {
    float* dr = d_recv + r * dim;
    for (int64_t i = 0; i < senders; ++i) {
      const int64_t t = r * senders + i;
      const float* xh = xhat + t * dim;
      const float* dm = d_mem + t * dim;
      const float* dx = (d_extra != nullptr && t < extra_pairs) ? d_extra + t * dim : nullptr;
      float* dp = d_pre + t * dim;
      relu_norm_backward(dm, dx, xh, rstd[t], gamma, beta, dp, acc_gamma, acc_beta, nv, inv_dim);
      add_row(dr, dp, nv);
      add_row(d_send + i * dim, dp, nv);
    }
  }
}

JP_KERNEL_CLONES
void sft_rpe_embed_forward(const float* rpe, const float* weight_t, const float* bias,
                           const float* gamma, const float* beta, float* xhat, float* rstd,
                           float* e, int64_t rows, int64_t channels, int64_t dim, float eps) {
  check_rows(dim, rows);
  const int nv = static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  for (int64_t t = 0; t < rows; ++t) {
    const float* in = rpe + t * channels;
    float* xh = xhat + t * dim;
    for (int k = 0; k < nv; ++k) {
      Vec x = load(bias + k * kLanes);
      for (int64_t c = 0; c < channels; ++c) {
        x += splat(in[c]) * load(weight_t + c * dim + k * kLanes);
      }
      store(xh + k * kLanes, x);
    }
    rstd[t] = normalise_relu(xh, gamma, beta, e + t * dim, nv, inv_dim, eps);
  }
}

JP_KERNEL_CLONES
void sft_rpe_embed_backward(const float* d_e, const float* xhat, const float* rstd,
                            const float* gamma, const float* beta, float* d_x, float* acc_gamma,
                            float* acc_beta, float* acc_bias, int64_t rows, int64_t dim) {
  check_rows(dim, rows);
  const int nv = static_cast<int>(dim / kLanes);
  const float inv_dim = 1.f / static_cast<float>(dim);
  for (int64_t t = 0; t < rows; ++t) {
    const float* xh = xhat + t * dim;
    const float* de = d_e + t * dim;
    float* dx = d_x + t * dim;
    relu_norm_backward(de, nullptr, xh, rstd[t], gamma, beta, dx, acc_gamma, acc_beta, nv, inv_dim);
    add_row(acc_bias, dx, nv);
  }
}

JP_KERNEL_CLONES
void sft_attention_forward(const float* mem, const float* qk, const float* mask, float* agg,
                           float* weight_sum, int64_t rows, int64_t senders, int64_t dim) {
  static_assert(kAttentionHeads == kLanes, "the head scores of one memory row are one vector");
  check_rows(dim, rows * senders);
  JP_CHECK(senders >= 1, "sft_attention_forward: no senders");
  float* w = scratch(senders * kLanes);
  if (dim == 128) {
    attention_forward_impl<16>(mem, qk, mask, agg, weight_sum, rows, senders, dim, w);
  } else {
    attention_forward_impl<0>(mem, qk, mask, agg, weight_sum, rows, senders, dim, w);
  }
}

JP_KERNEL_CLONES
void sft_attention_backward(const float* mem, const float* qk, const float* mask,
                            const float* d_agg, const float* d_weight_sum, float* d_mem,
                            float* d_qk, int64_t rows, int64_t senders, int64_t dim) {
  check_rows(dim, rows * senders);
  JP_CHECK(senders >= 1, "sft_attention_backward: no senders");
  float* buf = scratch(2 * senders * kLanes);
  float* p = buf;
  float* ds = buf + senders * kLanes;
  if (dim == 128) {
    attention_backward_impl<16>(mem, qk, mask, d_agg, d_weight_sum, d_mem, d_qk, rows, senders, dim,
                                p, ds);
  } else {
    attention_backward_impl<0>(mem, qk, mask, d_agg, d_weight_sum, d_mem, d_qk, rows, senders, dim,
                               p, ds);
  }
}

}  // namespace jp::models::kernels
