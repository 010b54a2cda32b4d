#include "jp/models/layers/packed_linear.h"

#include <algorithm>
#include <cstring>
#include <utility>

#include "jp/core/check.h"
#include "jp/models/parallel.h"
#include "jp/models/precision.h"

namespace jp::models {

namespace {

constexpr int64_t kMaxDim = 1024;
// Rows per parallel chunk: enough that a chunk's GEMM dwarfs the fork.
constexpr int64_t kRowGrain = 96;
// Rows of x summed in registers per block of the weight gradient d_y^T x; the block sums are
// added to d_W in row order (blocked like a BLAS's K loop, so that a sum over the thousands of
// rows of a large batch does not run in one float32 accumulator).
constexpr int64_t kSumBlock = 256;

bool cpu_float(const torch::Tensor& t) {
  return t.defined() && t.device().is_cpu() && t.scalar_type() == torch::kFloat &&
         t.layout() == torch::kStrided;
}

bool packable(const torch::Tensor& w) {
  if (!cpu_float(w) || w.dim() != 2) return false;
  const int64_t n = w.size(0), k = w.size(1);
  return n >= 16 && n % 16 == 0 && n <= kMaxDim && k >= 1 && k <= kMaxDim && w.stride(1) == 1 &&
         w.stride(0) >= k;
}

bool rows_equal(const torch::Tensor& w, const std::vector<float>& copy) {
  const int64_t n = w.size(0), k = w.size(1), ldw = w.stride(0);
  const float* p = w.data_ptr<float>();
  for (int64_t r = 0; r < n; ++r) {
    if (std::memcmp(p + r * ldw, copy.data() + r * k, static_cast<size_t>(k) * sizeof(float)) !=
        0) {
      return false;
    }
  }
  return true;
}

}  // namespace

void WeightPacks::pack(const torch::Tensor& w, kernels::KernelIsa isa) {
  JP_CHECK(kernels::isa_supported(isa), "prepare_inference: ", kernels::isa_name(isa),
           " is not supported by this CPU");
  prepared_ = true;
  if (!packable(w)) return;
  Entry e;
  e.storage = w.storage();
  e.offset = w.storage_offset();
  e.n = w.size(0);
  e.k = w.size(1);
  e.ldw = w.stride(0);
  e.inference = w.is_inference();
  if (e.inference) {
    e.copy.resize(static_cast<size_t>(e.n * e.k));
    const float* p = w.data_ptr<float>();
    for (int64_t r = 0; r < e.n; ++r)
      std::copy(p + r * e.ldw, p + r * e.ldw + e.k, &e.copy[r * e.k]);
  } else {
    e.version = static_cast<int64_t>(w._version());
  }
  e.packed = kernels::pack_linear_weight(w.data_ptr<float>(), e.n, e.k, e.ldw, isa);
  std::erase_if(entries_, [&](const Entry& old) {
    return old.storage.unsafeGetStorageImpl() == e.storage.unsafeGetStorageImpl() &&
           old.offset == e.offset && old.n == e.n && old.k == e.k && old.ldw == e.ldw;
  });
  entries_.push_back(std::move(e));
}

const kernels::PackedB* WeightPacks::find(const torch::Tensor& w) const {
  if (entries_.empty() || !cpu_float(w) || w.dim() != 2) return nullptr;
  const c10::StorageImpl* storage = w.storage().unsafeGetStorageImpl();
  for (const auto& e : entries_) {
    if (e.storage.unsafeGetStorageImpl() != storage || e.offset != w.storage_offset() ||
        e.n != w.size(0) || e.k != w.size(1) || e.ldw != w.stride(0) || w.stride(1) != 1) {
      continue;
    }
    if (e.inference != w.is_inference()) return nullptr;
    const bool unchanged =
        e.inference ? rows_equal(w, e.copy) : e.version == static_cast<int64_t>(w._version());
    return unchanged ? &e.packed : nullptr;
  }
  return nullptr;
}

void prepare_inference(torch::nn::Module& root, kernels::KernelIsa isa) {
  JP_CHECK(kernels::isa_supported(isa), "prepare_inference: ", kernels::isa_name(isa),
           " is not supported by this CPU");
  root.eval();
  root.apply([isa](torch::nn::Module& module) {
    if (auto* packed = dynamic_cast<InferencePacked*>(&module)) packed->pack_weights(isa);
  });
}

void drop_inference(torch::nn::Module& root) {
  root.apply([](torch::nn::Module& module) {
    if (auto* packed = dynamic_cast<InferencePacked*>(&module)) packed->drop_packs();
  });
}

int64_t inference_pack_count(torch::nn::Module& root) {
  int64_t count = 0;
  root.apply([&count](torch::nn::Module& module) {
    if (auto* packed = dynamic_cast<InferencePacked*>(&module)) count += packed->pack_count();
  });
  return count;
}

namespace {

bool shapes_take(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  if (!cpu_float(x) || !packable(w) || x.dim() < 1 || x.size(-1) != w.size(1)) return false;
  return !b.defined() || (cpu_float(b) && b.dim() == 1 && b.size(0) == w.size(0));
}

bool grad_needed(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  return torch::GradMode::is_enabled() &&
         (x.requires_grad() || w.requires_grad() || (b.defined() && b.requires_grad()));
}

using torch::autograd::AutogradContext;
using torch::autograd::Variable;
using torch::autograd::variable_list;

// y [M, N] = x [M, K] W^T (+ b) with the rows split over torch's threads.
void gemm_rows(const float* x, int64_t m, const kernels::PackedB& packed, const float* bias,
               float* y) {
  const int64_t k = packed.k, n = packed.n;
  parallel_chunks(0, m, kRowGrain, [&](int64_t begin, int64_t end) {
    kernels::gemm(x + begin * k, end - begin, packed, y + begin * n, bias);
  });
}

// The training Linear: x [M, K] contiguous, W [N, K] (unit column stride), b [N] or empty.
class LinearTrainFunction : public torch::autograd::Function<LinearTrainFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, Variable x, Variable w, Variable b) {
    const int64_t m = x.size(0), k = x.size(1), n = w.size(0);
    const bool has_bias = b.numel() > 0;
    const auto packed = kernels::pack_linear_weight(w.data_ptr<float>(), n, k, w.stride(0));
    auto y = torch::empty({m, n}, x.options());
    gemm_rows(x.data_ptr<float>(), m, packed, nullptr, y.data_ptr<float>());
    // The bias after the product, as ATen's addmm adds it. Added first, in the GEMM's
    // accumulators (with every Linear layer on this path), the golden gradients' deviation from
    // the reference's was 1.2-2.2x larger (TrainingGolden.LossGradient..., scene 194e339a).
    if (has_bias) y.add_(b);
    ctx->save_for_backward({x, w});
    ctx->saved_data["has_bias"] = has_bias;
    return {y};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto& x = saved[0];
    const auto& w = saved[1];
    const bool has_bias = ctx->saved_data["has_bias"].toBool();
    const int64_t m = x.size(0), k = x.size(1), n = w.size(0);
    const auto dy = grads[0].contiguous();
    const bool wide_k = k % 16 == 0;  // the packed kernels' output width
    Variable dx, dw, db;
    if (ctx->needs_input_grad(0)) {
      if (wide_k) {
        // d_x = d_y W: B = W [N, K], row-major.
        const auto packed = kernels::pack_matrix(w.data_ptr<float>(), n, k, w.stride(0));
        dx = torch::empty({m, k}, x.options());
        gemm_rows(dy.data_ptr<float>(), m, packed, nullptr, dx.data_ptr<float>());
      } else {
        dx = at::mm(dy, w);
      }
    }
    if (ctx->needs_input_grad(1)) {
      if (wide_k) {
        // d_W [N, K] = d_y^T x: each thread its own rows of d_W, each summed over the M rows of x
        // in blocks of kSumBlock, in order.
        dw = torch::zeros({n, k}, x.options());
        const float* dyp = dy.data_ptr<float>();
        const float* xp = x.data_ptr<float>();
        float* dwp = dw.data_ptr<float>();
        parallel_chunks(0, n, 16, [&](int64_t begin, int64_t end) {
          for (int64_t r0 = 0; r0 < m; r0 += kSumBlock) {
            kernels::gemm_tn_acc(dyp + r0 * n + begin, n, xp + r0 * k, k, dwp + begin * k,
                                 end - begin, k, std::min(kSumBlock, m - r0));
          }
        });
      } else {
        dw = at::mm(dy.t(), x);
      }
    }
    if (has_bias && ctx->needs_input_grad(2)) db = dy.sum(0);
    return {dx, dw, db};
  }
};

}  // namespace

bool packed_linear_applies(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  return shapes_take(x, w, b) && !grad_needed(x, w, b);
}

bool linear_train_applies(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  return shapes_take(x, w, b) && grad_needed(x, w, b) && !autocast_active(x.device());
}

torch::Tensor linear_train(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  JP_CHECK(linear_train_applies(x, w, b), "linear_train: inputs it does not take (x ", x.sizes(),
           ", w ", w.sizes(), ")");
  const int64_t k = w.size(1);
  auto sizes = x.sizes().vec();
  sizes.back() = w.size(0);
  if (x.numel() == 0) return at::linear(x, w, b);
  // LibTorch 1.13's custom functions take no undefined tensor inputs: no bias is an empty one.
  const auto bias = b.defined() ? b.contiguous() : torch::empty({0}, w.options());
  const auto y = LinearTrainFunction::apply(x.reshape({-1, k}).contiguous(), w, bias)[0];
  return x.dim() == 2 ? y : y.view(sizes);
}

torch::Tensor packed_linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b,
                            const kernels::PackedB* packed) {
  if (linear_train_applies(x, w, b) && x.numel() >= kTrainMinRows * x.size(-1)) {
    return linear_train(x, w, b);
  }
  if (packed == nullptr || !packed_linear_applies(x, w, b) || x.numel() == 0) {
    return at::linear(x, w, b);
  }
  const int64_t n = w.size(0), k = w.size(1);
  JP_CHECK(packed->n == n && packed->k == k, "packed_linear: the pack is not of this weight");
  const auto xc = x.contiguous();
  const auto bc = b.defined() ? b.contiguous() : b;
  const int64_t m = xc.numel() / k;
  auto sizes = x.sizes().vec();
  sizes.back() = n;
  auto y = torch::empty(sizes, x.options());
  gemm_rows(xc.data_ptr<float>(), m, *packed, bc.defined() ? bc.data_ptr<float>() : nullptr,
            y.data_ptr<float>());
  return y;
}

torch::Tensor PackedLinearImpl::forward(const torch::Tensor& input) {
  return packed_linear(input, weight, bias, packs_.find(weight));
}

void PackedLinearImpl::train(bool on) {
  if (on) packs_.clear();
  torch::nn::LinearImpl::train(on);
}

}  // namespace jp::models
