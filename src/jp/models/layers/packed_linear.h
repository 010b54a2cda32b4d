// packed_linear(x, W, b) = x W^T + b through the packed GEMM kernel (layers/sft_kernels.h) when no
// gradient is needed, and through at::linear otherwise. The kernel picks its instruction set from
// the CPU, not from OpenBLAS's core type, and reads B = W^T packed once: the packed copy of each
// weight is cached per thread. An entry is found by W's storage (held weakly), data pointer,
// offset, sizes and strides, and is valid while W's version counter has not moved (every in-place
// op bumps it: optimizer steps, load_state_dict, copy_). Inference tensors have no version
// counter; their entry keeps a copy of W and is valid while W still equals it (a memcmp).
#pragma once

#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <memory>

#include "jp/models/layers/sft_kernels.h"

namespace jp::models {

// True when packed_linear() takes the packed kernel for these arguments: no autograd needed, CPU
// float32, W [N, K] with unit column stride, N % 16 == 0, N and K in [1, 1024], x [..., K],
// b undefined or [N].
bool packed_linear_applies(const torch::Tensor& x, const torch::Tensor& w,
                           const torch::Tensor& b = {});

// at::linear(x, w, b), through the packed kernel when packed_linear_applies(). Threads: the rows
// are split with at::parallel_for.
torch::Tensor packed_linear(const torch::Tensor& x, const torch::Tensor& w,
                            const torch::Tensor& b = {});

// W [N, K] (CPU float, unit column stride, N % 16 == 0, N and K <= 1024) packed for the packed
// GEMM kernels at kernels::active_isa(), from this thread's cache when still valid (see above). The pointer
// stays valid however the cache changes later.
std::shared_ptr<const kernels::PackedB> packed_weight(const torch::Tensor& w);

// Entries in this thread's packed-weight cache (for tests).
int64_t packed_weight_cache_size();

// torch::nn::Linear with the same parameters and state-dict names whose forward is packed_linear()
// above; `->as<torch::nn::Linear>()` still finds it.
class PackedLinearImpl : public torch::nn::LinearImpl {
 public:
  using torch::nn::LinearImpl::LinearImpl;
  torch::Tensor forward(const torch::Tensor& input);
};
TORCH_MODULE(PackedLinear);

}  // namespace jp::models
