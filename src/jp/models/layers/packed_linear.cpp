#include "jp/models/layers/packed_linear.h"

#include <algorithm>
#include <cstring>
#include <utility>

#include "jp/core/check.h"
#include "jp/models/parallel.h"

namespace jp::models {

namespace {

constexpr int64_t kMaxDim = 1024;
// Rows per parallel chunk: enough that a chunk's GEMM dwarfs the fork.
constexpr int64_t kRowGrain = 96;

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

bool packed_linear_applies(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  if (!cpu_float(x) || !packable(w) || x.dim() < 1 || x.size(-1) != w.size(1)) return false;
  if (b.defined() && (!cpu_float(b) || b.dim() != 1 || b.size(0) != w.size(0))) return false;
  const bool need_grad = torch::GradMode::is_enabled() && (x.requires_grad() || w.requires_grad() ||
                                                           (b.defined() && b.requires_grad()));
  return !need_grad;
}

torch::Tensor packed_linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b,
                            const kernels::PackedB* packed) {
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
  const float* xp = xc.data_ptr<float>();
  const float* bp = bc.defined() ? bc.data_ptr<float>() : nullptr;
  float* yp = y.data_ptr<float>();
  parallel_chunks(0, m, kRowGrain, [&](int64_t begin, int64_t end) {
    kernels::gemm(xp + begin * k, end - begin, *packed, yp + begin * n, bp);
  });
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
