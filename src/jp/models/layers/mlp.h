// The reference's MLP building block: nn.Sequential(Linear, LayerNorm, ReLU[, Linear, ...]).
// Children are numbered like the Python Sequential ("0" Linear, "1" LayerNorm, "2" ReLU, "3" ...)
// so parameter names match the reference state dict (e.g. `lane_net.aggre1.fc1.3.weight`).
#pragma once

#include <torch/nn/modules/container/sequential.h>

#include <cstdint>
#include <vector>

namespace jp::models {

// Appends Linear(in, out) -> LayerNorm(out, eps 1e-5) -> ReLU to `seq`.
void append_linear_norm_relu(torch::nn::Sequential& seq, int64_t in_features, int64_t out_features);

// Linear -> LN -> ReLU for each consecutive pair of `widths` (widths.size() >= 2), optionally
// ending with a plain Linear(widths.back(), final_out) when final_out > 0.
torch::nn::Sequential make_mlp(const std::vector<int64_t>& widths, int64_t final_out = 0);

// seq->forward(x) from module `first` on, with each run of Linear -> LayerNorm (-> ReLU) fused at
// CPU inference: a prepared PackedLinear's packed GEMM and, per block of rows while they are in
// cache, the LayerNorm (and the ReLU) in place (kernels::layer_norm_rows), where ATen would make
// three passes over the rows. Elsewhere (autograd, CUDA, a layer without its pack, a norm that
// is not over the Linear's width) each module's own forward: the same maths.
torch::Tensor mlp_forward(torch::nn::Sequential& seq, const torch::Tensor& x, size_t first = 0);

}  // namespace jp::models
