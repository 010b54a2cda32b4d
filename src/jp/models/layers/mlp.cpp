#include "jp/models/layers/mlp.h"

#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>

#include <algorithm>

#include "jp/core/check.h"
#include "jp/models/layers/packed_linear.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/parallel.h"

namespace jp::models {

void append_linear_norm_relu(torch::nn::Sequential& seq, int64_t in_features,
                             int64_t out_features) {
  seq->push_back(PackedLinear(in_features, out_features));
  seq->push_back(
      torch::nn::LayerNorm(torch::nn::LayerNormOptions({out_features}).eps(1e-5)));
  seq->push_back(torch::nn::ReLU());
}

torch::nn::Sequential make_mlp(const std::vector<int64_t>& widths, int64_t final_out) {
  JP_CHECK(widths.size() >= 2, "make_mlp needs at least an input and an output width");
  torch::nn::Sequential seq;
  for (size_t idx = 0; idx + 1 < widths.size(); ++idx) {
    append_linear_norm_relu(seq, widths[idx], widths[idx + 1]);
  }
  if (final_out > 0) seq->push_back(PackedLinear(widths.back(), final_out));
  return seq;
}

namespace {

// relu?(LN(x W^T + b)) on the packed kernels, or an undefined tensor where they do not apply.
torch::Tensor linear_norm_fused(const torch::Tensor& x, const PackedLinearImpl& linear,
                                const torch::nn::LayerNormImpl& norm, bool relu) {
  const auto& w = linear.weight;
  const auto& b = linear.bias;
  const kernels::PackedB* packed = linear.packed();
  const auto& shape = norm.options.normalized_shape();
  const int64_t n = w.size(0), k = w.size(1);
  if (packed == nullptr || x.numel() == 0 || !packed_linear_applies(x, w, b) ||
      shape.size() != 1 || shape[0] != n || !norm.weight.defined() || !norm.bias.defined() ||
      (norm.weight.requires_grad() && torch::GradMode::is_enabled()) ||
      !norm.weight.device().is_cpu() || norm.weight.scalar_type() != torch::kFloat ||
      packed->n != n || packed->k != k) {
    return {};
  }
  const auto xc = x.contiguous();
  const int64_t m = xc.numel() / k;
  auto sizes = x.sizes().vec();
  sizes.back() = n;
  auto y = torch::empty(sizes, x.options());
  const float* xp = xc.data_ptr<float>();
  const float* bias = b.defined() ? b.data_ptr<float>() : nullptr;
  const float* gamma = norm.weight.data_ptr<float>();
  const float* beta = norm.bias.data_ptr<float>();
  const auto eps = static_cast<float>(norm.options.eps());
  float* yp = y.data_ptr<float>();
  // Blocks of 32 rows: the GEMM's output rows are normalised while they are in L1.
  constexpr int64_t kBlock = 32;
  parallel_chunks(0, m, 96, [&](int64_t begin, int64_t end) {
    for (int64_t r0 = begin; r0 < end; r0 += kBlock) {
      const int64_t rows = std::min(kBlock, end - r0);
      kernels::gemm(xp + r0 * k, rows, *packed, yp + r0 * n, bias);
      kernels::layer_norm_rows(yp + r0 * n, rows, n, gamma, beta, eps, relu);
    }
  });
  return y;
}

}  // namespace

torch::Tensor mlp_forward(torch::nn::Sequential& seq, const torch::Tensor& x, size_t first) {
  const size_t count = seq->size();
  torch::Tensor y = x;
  for (size_t i = first; i < count;) {
    const auto* linear = seq->ptr(i)->as<PackedLinearImpl>();
    const auto* norm = i + 1 < count ? seq->ptr(i + 1)->as<torch::nn::LayerNormImpl>() : nullptr;
    if (linear != nullptr && norm != nullptr) {
      const bool relu = i + 2 < count && seq->ptr(i + 2)->as<torch::nn::ReLUImpl>() != nullptr;
      auto fused = linear_norm_fused(y, *linear, *norm, relu);
      if (fused.defined()) {
        y = fused;
        i += relu ? 3 : 2;
        continue;
      }
    }
    y = (seq->begin() + static_cast<std::ptrdiff_t>(i))->forward(y);
    ++i;
  }
  return y;
}

}  // namespace jp::models
