// The torch layer over the torch-free pickle values (format/pickle.h): tensors in, tensors out.
#pragma once

#include <torch/types.h>

#include <string>

#include "jp/serialize/format/pickle.h"

namespace jp::serialize {

torch::ScalarType to_scalar_type(pickle::Dtype dtype);
// Throws jp::ContractError for a dtype torch.save's storages cannot hold (complex, quantized).
pickle::Dtype to_dtype(torch::ScalarType type);

// A tensor value: a contiguous CPU copy of `tensor` in its own storage, recorded at `location`.
pickle::ValuePtr tensor_value(const torch::Tensor& tensor, std::string location = "cpu");

// The CPU tensor of a kTensor value (its own memory: views of one storage do not share it).
// Throws jp::ContractError when `value` is not a tensor.
torch::Tensor to_tensor(const pickle::Value& value);

}  // namespace jp::serialize
