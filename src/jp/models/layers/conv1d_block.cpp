#include "jp/models/layers/conv1d_block.h"

#include <ATen/ATen.h>
#include <torch/autograd.h>
#include <torch/version.h>

#include <numeric>
#include <variant>

#include "jp/core/check.h"
#include "jp/models/layers/conv1d_kernels.h"
#include "jp/models/layers/conv1d_train.h"
#include "jp/models/layers/packed_linear.h"
#include "jp/models/parallel.h"

namespace jp::models {

Conv1dBlockImpl::Conv1dBlockImpl(const Conv1dBlockOptions& options) : options_(options) {
  const int64_t cout = options.out_channels();
  conv_ = register_module(
      "conv",
      torch::nn::Conv1d(torch::nn::Conv1dOptions(options.in_channels(), cout, options.kernel_size())
                            .stride(options.stride())
                            .padding((options.kernel_size() - 1) / 2)
                            .bias(false)));
  norm_ = register_module("norm", torch::nn::GroupNorm(torch::nn::GroupNormOptions(
                                      std::gcd(options.num_groups(), cout), cout)));
}

torch::Tensor Conv1dBlockImpl::forward(const torch::Tensor& x) {
  auto out = norm_(conv_(x));
  if (options_.activation()) out.relu_();
  return out;
}

torch::Tensor Conv1dBlockImpl::forward_channels_last(const torch::Tensor& x) {
  return channels_last::group_norm(channels_last::conv1d(x, *conv_, packs_), *norm_, {},
                                   options_.activation());
}

torch::Tensor Conv1dBlockImpl::forward_train_channels_last(const torch::Tensor& x) {
  return channels_last::conv_norm_train(x, *conv_, *norm_, {}, options_.activation());
}

bool Conv1dBlockImpl::train_kernels_take() const {
  return channels_last::train_kernels_take(*conv_, *norm_);
}

bool Conv1dBlockImpl::channels_last_applicable() const {
  return channels_last::applicable(*conv_, *norm_, packs_);
}

void Conv1dBlockImpl::train(bool on) {
  if (on) packs_.clear();
  torch::nn::Module::train(on);
}

void Conv1dBlockImpl::pack_weights(kernels::KernelIsa isa) {
  packs_.pack(channels_last::gemm_weight(*conv_), isa);
}

namespace channels_last {

namespace {

// Samples per parallel chunk of the row kernels (they are memory-light; avoid tiny tasks).
constexpr int64_t kGrain = 4;

bool cpu_float(const torch::Tensor& t) {
  return t.defined() && t.device().is_cpu() && t.scalar_type() == torch::kFloat;
}

}  // namespace

// LibTorch 1.x has its own variant (c10::get_if); LibTorch 2 uses std::variant.
#if TORCH_VERSION_MAJOR >= 2
using std::get_if;
using std::holds_alternative;
#else
using c10::get_if;
using c10::holds_alternative;
#endif

torch::Tensor gemm_weight(const torch::nn::Conv1dImpl& conv) {
  const auto& weight = conv.weight;                                          // [O, C, k]
  return weight.reshape({weight.size(0), weight.size(1) * weight.size(2)});  // no copy
}

bool kernel_geometry(const torch::nn::Conv1dImpl& conv, const torch::nn::GroupNormImpl& norm) {
  const auto& co = conv.options;
  const int64_t k = co.kernel_size()->at(0);
  const auto* pad = get_if<torch::ExpandingArray<1>>(&co.padding());
  const bool geometry = co.dilation()->at(0) == 1 && co.groups() == 1 && !co.bias() &&
                        pad != nullptr &&
                        ((k == 1 && (*pad)->at(0) == 0) || (k == 3 && (*pad)->at(0) == 1));
  const bool zero_padding = holds_alternative<torch::enumtype::kZeros>(co.padding_mode());
  return geometry && zero_padding && norm.options.num_groups() == 1 && norm.options.affine();
}

bool applicable(const torch::nn::Conv1dImpl& conv, const torch::nn::GroupNormImpl& norm,
                const WeightPacks& packs) {
  const bool need_grad =
      torch::GradMode::is_enabled() &&
      (conv.weight.requires_grad() || (norm.options.affine() && norm.weight.requires_grad()));
  return kernel_geometry(conv, norm) && !need_grad && cpu_float(conv.weight) &&
         cpu_float(norm.weight) && cpu_float(norm.bias) && packs.prepared();
}

torch::Tensor conv1d(const torch::Tensor& x, const torch::nn::Conv1dImpl& conv,
                     const WeightPacks& packs) {
  JP_CHECK(x.dim() == 3 && x.is_contiguous() && cpu_float(x),
           "channels_last::conv1d: x must be a contiguous CPU float [B, L, C], got ", x.sizes());
  const int64_t batch = x.size(0), length = x.size(1), channels = x.size(2);
  const auto& weight = conv.weight;  // [O, C, k]
  const int64_t out_channels = weight.size(0);
  const int64_t k = weight.size(2);
  const int64_t stride = conv.options.stride()->at(0);
  JP_CHECK(weight.size(1) == channels, "channels_last::conv1d: ", channels,
           " input channels for a weight of ", weight.sizes());
  const int64_t out_length = kernels::conv3_out_length(length, stride);
  const auto w = gemm_weight(conv);                // [O, C k]
  const kernels::PackedB* packed = packs.find(w);  // null: at::linear (narrow or changed weight)
  return packed_linear(conv_rows(x, k, stride), w, {}, packed)
      .view({batch, out_length, out_channels});
}

torch::Tensor conv_rows(const torch::Tensor& x, int64_t kernel, int64_t stride) {
  const int64_t batch = x.size(0), length = x.size(1), channels = x.size(2);
  const int64_t out_length = kernels::conv3_out_length(length, stride);
  if (kernel == 1) {
    // Rows stride * t of x; a strided view (no copy) when the stride divides the length.
    return stride == 1 ? x.view({batch * length, channels})
                       : x.slice(1, 0, length, stride).reshape({batch * out_length, channels});
  }
  auto col = at::empty({batch * out_length, 3 * channels}, x.options());
  const float* xp = x.data_ptr<float>();
  float* cp = col.data_ptr<float>();
  parallel_chunks(0, batch, kGrain, [&](int64_t begin, int64_t end) {
    kernels::conv3_im2col(xp + begin * length * channels, cp + begin * out_length * 3 * channels,
                          end - begin, length, channels, stride);
  });
  return col;
}

torch::Tensor group_norm(torch::Tensor x, const torch::nn::GroupNormImpl& norm,
                         const torch::Tensor& residual, bool relu, bool last_step_only) {
  JP_CHECK(x.dim() == 3 && x.is_contiguous() && cpu_float(x),
           "channels_last::group_norm: x must be a contiguous CPU float [B, L, C], got ",
           x.sizes());
  const int64_t batch = x.size(0), length = x.size(1), channels = x.size(2);
  JP_CHECK(norm.options.num_channels() == channels, "channels_last::group_norm: ", channels,
           " channels for a GroupNorm of ", norm.options.num_channels());
  JP_CHECK(!residual.defined() ||
               (residual.sizes() == x.sizes() && residual.is_contiguous() && cpu_float(residual)),
           "channels_last::group_norm: residual must be a contiguous CPU float like x");
  const int64_t from = last_step_only ? length - 1 : 0;
  auto y = last_step_only ? at::empty({batch, channels}, x.options()) : x;
  const float* xp = x.data_ptr<float>();
  float* yp = y.data_ptr<float>();
  const float* rp = residual.defined() ? residual.data_ptr<float>() : nullptr;
  const float* gamma = norm.weight.data_ptr<float>();
  const float* beta = norm.bias.data_ptr<float>();
  const auto eps = static_cast<float>(norm.options.eps());
  const int64_t n = length * channels;
  parallel_chunks(0, batch, kGrain, [&](int64_t begin, int64_t end) {
    kernels::group_norm1(xp + begin * n, yp + begin * (length - from) * channels, gamma, beta,
                         rp != nullptr ? rp + begin * n : nullptr, end - begin, length, channels,
                         eps, relu, from);
  });
  return y;
}

}  // namespace channels_last

}  // namespace jp::models
