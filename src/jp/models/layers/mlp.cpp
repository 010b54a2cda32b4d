#include "jp/models/layers/mlp.h"

#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>

#include "jp/core/check.h"
#include "jp/models/layers/packed_linear.h"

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

}  // namespace jp::models
