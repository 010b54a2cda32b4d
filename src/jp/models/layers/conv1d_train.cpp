#include "jp/models/layers/conv1d_train.h"

#include <ATen/ATen.h>
#include <torch/autograd.h>

#include <algorithm>

#include "jp/core/check.h"
#include "jp/models/layers/conv1d_block.h"
#include "jp/models/layers/conv1d_kernels.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/parallel.h"
#include "jp/models/precision.h"

namespace jp::models::channels_last {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::Variable;
using torch::autograd::variable_list;

// Samples per chunk of the per-sample kernels; rows per chunk of the GEMMs; rows of x summed per
// block of a weight gradient, in order (the sums do not depend on the thread count).
constexpr int64_t kSampleGrain = 4;
constexpr int64_t kRowGrain = 96;
constexpr int64_t kSumBlock = 256;

bool cpu_float(const torch::Tensor& t) {
  return t.defined() && t.device().is_cpu() && t.scalar_type() == torch::kFloat;
}

// y [M, N] = a [M, K] B with the rows split over torch's threads.
void gemm_rows(const float* a, int64_t m, const kernels::PackedB& packed, float* y) {
  parallel_chunks(0, m, kRowGrain, [&](int64_t begin, int64_t end) {
    kernels::gemm(a + begin * packed.k, end - begin, packed, y + begin * packed.n);
  });
}

class ConvNormFunction : public torch::autograd::Function<ConvNormFunction> {
 public:
  // x [B, L, C], weight [O, C, k], gamma / beta [O], residual [B, L', O] or empty.
  static variable_list forward(AutogradContext* ctx, Variable x, Variable weight, Variable gamma,
                               Variable beta, Variable residual, int64_t stride, double eps,
                               bool relu) {
    const int64_t batch = x.size(0), length = x.size(1);
    const int64_t out_channels = weight.size(0), kernel = weight.size(2);
    const int64_t out_length = kernels::conv3_out_length(length, stride);
    const int64_t k = weight.size(1) * kernel;
    const auto w = weight.reshape({out_channels, k});
    const auto rows = conv_rows(x, kernel, stride).contiguous();
    const auto packed = kernels::pack_linear_weight(w.data_ptr<float>(), out_channels, k, k);
    auto h = at::empty({batch, out_length, out_channels}, x.options());
    gemm_rows(rows.data_ptr<float>(), batch * out_length, packed, h.data_ptr<float>());
    auto y = at::empty_like(h);
    const bool has_residual = residual.numel() > 0;
    const float* hp = h.data_ptr<float>();
    float* yp = y.data_ptr<float>();
    const float* rp = has_residual ? residual.data_ptr<float>() : nullptr;
    const float* gp = gamma.data_ptr<float>();
    const float* bp = beta.data_ptr<float>();
    const int64_t n = out_length * out_channels;
    parallel_chunks(0, batch, kSampleGrain, [&](int64_t begin, int64_t end) {
      kernels::group_norm1(hp + begin * n, yp + begin * n, gp, bp,
                           rp != nullptr ? rp + begin * n : nullptr, end - begin, out_length,
                           out_channels, static_cast<float>(eps), relu, 0);
    });
    ctx->save_for_backward({x, weight, gamma, h, y});
    ctx->saved_data["stride"] = stride;
    ctx->saved_data["eps"] = eps;
    ctx->saved_data["relu"] = relu;
    ctx->saved_data["residual"] = has_residual;
    return {y};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto& x = saved[0];
    const auto& weight = saved[1];
    const auto& gamma = saved[2];
    const auto& h = saved[3];
    const auto& y = saved[4];
    const int64_t stride = ctx->saved_data["stride"].toInt();
    const auto eps = static_cast<float>(ctx->saved_data["eps"].toDouble());
    const bool relu = ctx->saved_data["relu"].toBool();
    const bool has_residual = ctx->saved_data["residual"].toBool();
    const int64_t batch = h.size(0), out_length = h.size(1), out_channels = h.size(2);
    const int64_t channels = x.size(2), kernel = weight.size(2);
    const int64_t k = channels * kernel;
    const auto dy = grads[0].contiguous();

    // The GroupNorm (and ReLU, residual) backward, per sample.
    auto dh = at::empty_like(h);
    Variable dres;
    if (has_residual && ctx->needs_input_grad(4)) dres = at::empty_like(h);
    auto dgamma_b = at::empty({batch, out_channels}, h.options());
    auto dbeta_b = at::empty({batch, out_channels}, h.options());
    {
      const float* hp = h.data_ptr<float>();
      const float* yp = y.data_ptr<float>();
      const float* dyp = dy.data_ptr<float>();
      const float* gp = gamma.data_ptr<float>();
      float* dhp = dh.data_ptr<float>();
      float* drp = dres.defined() ? dres.data_ptr<float>() : nullptr;
      float* dgp = dgamma_b.data_ptr<float>();
      float* dbp = dbeta_b.data_ptr<float>();
      const int64_t n = out_length * out_channels;
      parallel_chunks(0, batch, kSampleGrain, [&](int64_t begin, int64_t end) {
        kernels::group_norm1_backward(hp + begin * n, yp + begin * n, dyp + begin * n, gp,
                                      dhp + begin * n, drp != nullptr ? drp + begin * n : nullptr,
                                      dgp + begin * out_channels, dbp + begin * out_channels,
                                      end - begin, out_length, out_channels, eps, relu);
      });
    }
    const int64_t m = batch * out_length;
    const auto dh2 = dh.view({m, out_channels});
    const auto w = weight.reshape({out_channels, k});

    Variable dx, dw;
    if (ctx->needs_input_grad(0)) {
      // d_rows [M, k] = d_h W, B = W [O, k] row-major.
      torch::Tensor drows;
      if (k % 16 == 0) {
        const auto packed = kernels::pack_matrix(w.data_ptr<float>(), out_channels, k, k);
        drows = at::empty({m, k}, h.options());
        gemm_rows(dh2.data_ptr<float>(), m, packed, drows.data_ptr<float>());
      } else {
        drows = at::mm(dh2, w);
      }
      const int64_t length = x.size(1);
      if (kernel == 3) {
        dx = at::empty_like(x);
        const float* rp = drows.data_ptr<float>();
        float* dxp = dx.data_ptr<float>();
        parallel_chunks(0, batch, kSampleGrain, [&](int64_t begin, int64_t end) {
          kernels::conv3_col2im(rp + begin * out_length * k, dxp + begin * length * channels,
                                end - begin, length, channels, stride);
        });
      } else if (stride == 1) {
        dx = drows.view({batch, length, channels});
      } else {
        dx = at::zeros_like(x);
        dx.slice(1, 0, length, stride).copy_(drows.view({batch, out_length, channels}));
      }
    }
    if (ctx->needs_input_grad(1)) {
      // d_W [O, k] = d_h^T rows: each thread its own rows of d_W, summed over the M rows in
      // blocks of kSumBlock, in order.
      const auto rows = conv_rows(x, kernel, stride).contiguous();
      torch::Tensor dw2;
      if (k % 16 == 0) {
        dw2 = at::zeros({out_channels, k}, h.options());
        const float* dhp = dh2.data_ptr<float>();
        const float* rp = rows.data_ptr<float>();
        float* dwp = dw2.data_ptr<float>();
        parallel_chunks(0, out_channels, 16, [&](int64_t begin, int64_t end) {
          for (int64_t r0 = 0; r0 < m; r0 += kSumBlock) {
            kernels::gemm_tn_acc(dhp + r0 * out_channels + begin, out_channels, rp + r0 * k, k,
                                 dwp + begin * k, end - begin, k, std::min(kSumBlock, m - r0));
          }
        });
      } else {
        dw2 = at::mm(dh2.t(), rows);
      }
      dw = dw2.view(weight.sizes());
    }
    Variable dgamma, dbeta;
    if (ctx->needs_input_grad(2)) dgamma = dgamma_b.sum(0);
    if (ctx->needs_input_grad(3)) dbeta = dbeta_b.sum(0);
    return {dx, dw, dgamma, dbeta, dres, Variable(), Variable(), Variable()};
  }
};

}  // namespace

bool train_kernels_take(const torch::nn::Conv1dImpl& conv, const torch::nn::GroupNormImpl& norm) {
  // The packed kernels take N and K up to 1024 (sft_kernels.h): O, and C_in k.
  constexpr int64_t kMaxDim = 1024;
  const auto& w = conv.weight;
  return kernel_geometry(conv, norm) && w.dim() == 3 && w.size(0) % 16 == 0 &&
         w.size(0) <= kMaxDim && w.size(1) * w.size(2) <= kMaxDim && w.is_contiguous() &&
         cpu_float(w) && cpu_float(norm.weight) && cpu_float(norm.bias);
}

torch::Tensor conv_norm_train(const torch::Tensor& x, const torch::nn::Conv1dImpl& conv,
                              const torch::nn::GroupNormImpl& norm, const torch::Tensor& residual,
                              bool relu) {
  JP_CHECK(train_kernels_take(conv, norm) && cpu_float(x) && x.dim() == 3 && x.is_contiguous() &&
               x.size(2) == conv.weight.size(1) && !autocast_active(x.device()),
           "channels_last::conv_norm_train: inputs it does not take (x ", x.sizes(), ", weight ",
           conv.weight.sizes(), ")");
  const int64_t stride = conv.options.stride()->at(0);
  const int64_t out_length = kernels::conv3_out_length(x.size(1), stride);
  JP_CHECK(
      !residual.defined() ||
          (cpu_float(residual) && residual.is_contiguous() &&
           residual.sizes() == torch::IntArrayRef({x.size(0), out_length, conv.weight.size(0)})),
      "channels_last::conv_norm_train: residual must be a contiguous CPU float [B, L', O]");
  const auto res = residual.defined() ? residual : at::empty({0}, x.options());
  return ConvNormFunction::apply(x, conv.weight, norm.weight, norm.bias, res, stride,
                                 norm.options.eps(), relu)[0];
}

}  // namespace jp::models::channels_last
