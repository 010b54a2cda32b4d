#include "jp/serialize/tensor_value.h"

#include <cstring>
#include <memory>

#include "jp/core/check.h"

namespace jp::serialize {

using pickle::Dtype;

torch::ScalarType to_scalar_type(Dtype dtype) {
  switch (dtype) {
    case Dtype::kFloat32: return torch::kFloat32;
    case Dtype::kFloat64: return torch::kFloat64;
    case Dtype::kFloat16: return torch::kFloat16;
    case Dtype::kBFloat16: return torch::kBFloat16;
    case Dtype::kInt64: return torch::kInt64;
    case Dtype::kInt32: return torch::kInt32;
    case Dtype::kInt16: return torch::kInt16;
    case Dtype::kInt8: return torch::kInt8;
    case Dtype::kUInt8: return torch::kUInt8;
    case Dtype::kBool: return torch::kBool;
  }
  return torch::kUInt8;
}

Dtype to_dtype(torch::ScalarType type) {
  for (const Dtype dtype : {Dtype::kFloat32, Dtype::kFloat64, Dtype::kFloat16, Dtype::kBFloat16,
                            Dtype::kInt64, Dtype::kInt32, Dtype::kInt16, Dtype::kInt8,
                            Dtype::kUInt8, Dtype::kBool}) {
    if (to_scalar_type(dtype) == type) return dtype;
  }
  JP_CHECK(false, "pickle: unsupported tensor dtype ", c10::toString(type));
  return Dtype::kUInt8;
}

pickle::ValuePtr tensor_value(const torch::Tensor& tensor, std::string location) {
  const auto data = tensor.detach().to(torch::kCPU).contiguous();
  auto storage = std::make_shared<pickle::Storage>();
  storage->dtype = to_dtype(data.scalar_type());
  storage->numel = data.numel();
  storage->location = std::move(location);
  storage->bytes.resize(data.nbytes());
  if (data.nbytes() > 0) std::memcpy(storage->bytes.data(), data.data_ptr(), data.nbytes());
  pickle::TensorView view;
  view.storage = std::move(storage);
  view.sizes = data.sizes().vec();
  view.strides = data.strides().vec();
  return pickle::Value::from_view(std::move(view));
}

torch::Tensor to_tensor(const pickle::Value& value) {
  JP_CHECK(value.is(pickle::Value::Kind::kTensor) && value.tensor.storage != nullptr,
           "to_tensor: a ", value.kind_name(), ", not a tensor");
  const pickle::TensorView& view = value.tensor;
  const auto options = torch::TensorOptions().dtype(to_scalar_type(view.storage->dtype));
  for (const int64_t size : view.sizes) {
    if (size == 0) return torch::empty(view.sizes, options);
  }
  auto flat = torch::empty({view.storage->numel}, options);
  if (!view.storage->bytes.empty()) {
    std::memcpy(flat.data_ptr(), view.storage->bytes.data(), view.storage->bytes.size());
  }
  // The reader checked that the view lies inside the storage.
  return flat.as_strided(view.sizes, view.strides, view.offset);
}

}  // namespace jp::serialize
