#include "jp/models/layers/packed_linear.h"

#include <ATen/Parallel.h>
#include <c10/util/intrusive_ptr.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <utility>
#include <vector>

#include "jp/core/check.h"
#include "jp/models/layers/sft_kernels.h"

namespace jp::models {

namespace {

constexpr int64_t kMaxDim = 1024;
constexpr size_t kMaxCacheEntries = 512;
// Rows per parallel chunk: enough that a chunk's GEMM dwarfs the fork.
constexpr int64_t kRowGrain = 96;

bool cpu_float(const torch::Tensor& t) {
  return t.device().is_cpu() && t.scalar_type() == torch::kFloat && t.layout() == torch::kStrided;
}

struct CacheEntry {
  explicit CacheEntry(c10::weak_intrusive_ptr<c10::StorageImpl> s) : storage(std::move(s)) {}
  c10::weak_intrusive_ptr<c10::StorageImpl> storage;
  const void* data = nullptr;
  int64_t offset = 0, n = 0, k = 0, ldw = 0;
  int64_t version = 0;
  // Inference tensors have no version counter: their entry keeps a copy of W ([N, K]) and is
  // valid while W still equals it.
  std::vector<float> copy;
  // Shared, so that a caller's copy outlives the entry (later calls may refresh or drop it).
  std::shared_ptr<const kernels::PackedB> packed;
};

std::vector<CacheEntry>& cache() {
  thread_local std::vector<CacheEntry> entries;
  return entries;
}

bool same_as_copy(const torch::Tensor& w, const std::vector<float>& copy) {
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

// Packs w into e (and, for an inference tensor, keeps the copy it is checked against).
void refresh(CacheEntry& e, const torch::Tensor& w, bool inference) {
  e.packed = std::make_shared<const kernels::PackedB>(
      kernels::pack_linear_weight(w.data_ptr<float>(), e.n, e.k, e.ldw));
  if (inference) {
    e.copy.resize(static_cast<size_t>(e.n * e.k));
    const float* p = w.data_ptr<float>();
    for (int64_t r = 0; r < e.n; ++r)
      std::copy(p + r * e.ldw, p + r * e.ldw + e.k, &e.copy[r * e.k]);
  } else {
    e.version = w._version();
  }
}

}  // namespace

std::shared_ptr<const kernels::PackedB> packed_weight(const torch::Tensor& w) {
  JP_CHECK(w.defined() && cpu_float(w) && w.dim() == 2 && w.stride(1) == 1,
           "packed_weight: needs a CPU float [N, K] weight with unit column stride");
  const bool inference = w.is_inference();
  const c10::StorageImpl* storage = w.storage().unsafeGetStorageImpl();
  const void* data = w.storage().data();
  auto& entries = cache();
  for (auto& e : entries) {
    if (e.storage.expired() || e.storage._unsafe_get_target() != storage) continue;
    if (e.data == data && e.offset == w.storage_offset() && e.n == w.size(0) && e.k == w.size(1) &&
        e.ldw == w.stride(0)) {
      const bool valid = e.packed->isa == kernels::active_isa() &&
                         (inference ? same_as_copy(w, e.copy) : e.version == w._version());
      if (!valid) refresh(e, w, inference);
      return e.packed;
    }
  }
  if (entries.size() >= kMaxCacheEntries) {
    std::erase_if(entries, [](const CacheEntry& e) { return e.storage.expired(); });
    if (entries.size() >= kMaxCacheEntries) entries.clear();
  }
  CacheEntry e(w.storage().getWeakStorageImpl());
  e.data = data;
  e.offset = w.storage_offset();
  e.n = w.size(0);
  e.k = w.size(1);
  e.ldw = w.stride(0);
  refresh(e, w, inference);
  entries.push_back(std::move(e));
  return entries.back().packed;
}

bool packed_linear_applies(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  if (!x.defined() || !w.defined() || !cpu_float(x) || !cpu_float(w) || w.dim() != 2 ||
      x.dim() < 1) {
    return false;
  }
  const int64_t n = w.size(0), k = w.size(1);
  if (n < 16 || n % 16 != 0 || n > kMaxDim || k < 1 || k > kMaxDim || w.stride(1) != 1 ||
      w.stride(0) < k || x.size(-1) != k) {
    return false;
  }
  if (b.defined() && (!cpu_float(b) || b.dim() != 1 || b.size(0) != n)) return false;
  const bool need_grad = torch::GradMode::is_enabled() && (x.requires_grad() || w.requires_grad() ||
                                                           (b.defined() && b.requires_grad()));
  return !need_grad;
}

torch::Tensor packed_linear(const torch::Tensor& x, const torch::Tensor& w,
                            const torch::Tensor& b) {
  if (!packed_linear_applies(x, w, b) || x.numel() == 0) return at::linear(x, w, b);
  const int64_t n = w.size(0), k = w.size(1);
  const auto xc = x.contiguous();
  const auto bc = b.defined() ? b.contiguous() : b;
  const int64_t m = xc.numel() / k;
  auto sizes = x.sizes().vec();
  sizes.back() = n;
  auto y = torch::empty(sizes, x.options());
  const auto packed_ptr = packed_weight(w);
  const kernels::PackedB& packed = *packed_ptr;
  const float* xp = xc.data_ptr<float>();
  const float* bp = bc.defined() ? bc.data_ptr<float>() : nullptr;
  float* yp = y.data_ptr<float>();
  at::parallel_for(0, m, kRowGrain, [&](int64_t begin, int64_t end) {
    kernels::gemm(xp + begin * k, end - begin, packed, yp + begin * n, bp);
  });
  return y;
}

int64_t packed_weight_cache_size() { return static_cast<int64_t>(cache().size()); }

torch::Tensor PackedLinearImpl::forward(const torch::Tensor& input) {
  return packed_linear(input, weight, bias);
}

}  // namespace jp::models
