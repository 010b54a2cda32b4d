// Packed weights for the fused CPU inference kernels, owned by the modules that read them.
//
// `prepare_inference(model, isa)` switches a model to eval mode and has every module that uses
// the packed GEMM kernels (layers/sft_kernels.h) pack its weights, or the column and row blocks
// of them it multiplies by, once, for one instruction set. The packs live in the module
// (WeightPacks); there is no process-wide cache and no process-wide ISA. `train()` drops them, and
// a pack is used only while its weight is the one it was packed from, unchanged: the same
// storage, offset, sizes and strides, and the same version counter (every in-place write bumps
// it: load_state_dict, copy_, optimizer steps). A weight without a version counter (an inference
// tensor) is compared with a copy kept at packing. Where no valid pack exists the module runs
// the ATen maths instead: same results, slower. So after changing weights, prepare again.
#pragma once

#include <c10/core/Storage.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <vector>

#include "jp/models/layers/sft_kernels.h"

namespace jp::models {

// The packs of one module: each a weight W [N, K] (or a view of one) packed as B = W^T.
class WeightPacks {
 public:
  // Packs w for `isa` when the kernels can take it (CPU float, unit column stride, N % 16 == 0,
  // N and K in [1, 1024]); otherwise nothing is stored and find(w) stays null. A pack of the
  // same view is replaced.
  void pack(const torch::Tensor& w, kernels::KernelIsa isa);
  // The pack of exactly this view of exactly this weight, when it is still valid (see above);
  // nullptr otherwise. Read-only: concurrent calls are safe.
  const kernels::PackedB* find(const torch::Tensor& w) const;
  void clear() {
    entries_.clear();
    prepared_ = false;
  }
  int64_t size() const { return static_cast<int64_t>(entries_.size()); }
  // pack() was called since the last clear(), whether or not its weight could be packed: the
  // owner was prepared for inference and not switched to training since.
  bool prepared() const { return prepared_; }

 private:
  struct Entry {
    c10::Storage storage;  // held: its address cannot be reused while the pack exists
    int64_t offset = 0, n = 0, k = 0, ldw = 0;
    bool inference = false;
    int64_t version = 0;      // the weight's version counter at packing
    std::vector<float> copy;  // inference tensors: W [N, K] at packing
    kernels::PackedB packed;
  };
  std::vector<Entry> entries_;
  bool prepared_ = false;
};

// A module whose forward uses packed weights when it has them.
class InferencePacked {
 public:
  virtual ~InferencePacked() = default;
  // Packs this module's own weights (not its children's) for `isa`, replacing earlier packs.
  virtual void pack_weights(kernels::KernelIsa isa) = 0;
  virtual void drop_packs() = 0;
  // Packs held by this module.
  virtual int64_t pack_count() const = 0;
};

// Puts `root` in eval mode and packs the weights of every module under it (itself included) for
// `isa` (refused with an exception if this CPU lacks it). Weights the kernels cannot take (CUDA,
// double, odd widths) stay unpacked and run ATen. Call it after loading the weights, before the
// first forward; not concurrently with a forward.
void prepare_inference(torch::nn::Module& root, kernels::KernelIsa isa = kernels::best_isa());
// Drops every pack under `root` (train() does the same).
void drop_inference(torch::nn::Module& root);
// Packs held under `root`; 0 means every forward runs the ATen maths.
int64_t inference_pack_count(torch::nn::Module& root);

// True when the packed kernel can compute x W^T + b: no autograd needed, CPU float32, W [N, K]
// with unit column stride, N % 16 == 0, N and K in [1, 1024], x [..., K], b undefined or [N].
bool packed_linear_applies(const torch::Tensor& x, const torch::Tensor& w,
                           const torch::Tensor& b = {});

// True when linear_train() can compute x W^T + b with its gradients: autograd needed (grad mode,
// an input that requires grad), CPU float32, no autocast, and the shapes of
// packed_linear_applies().
bool linear_train_applies(const torch::Tensor& x, const torch::Tensor& w,
                          const torch::Tensor& b = {});

// x W^T + b as one autograd function on the packed kernels (training: the weights change at every
// step, so W is packed on every call). Forward y = x W^T + b; backward
// d_x = d_y W (W^T packed) and d_W = d_y^T x (kernels::gemm_tn_acc, each thread its own rows of
// d_W: no per-thread partial sums), d_b = the column sums of d_y. Where K % 16 != 0 the two
// products of the backward run at::mm. Rows of x and of d_W are split over torch's threads; the
// results do not depend on the thread count. Only for linear_train_applies() inputs.
torch::Tensor linear_train(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b);

// packed_linear() runs linear_train() for inputs of at least this many rows. Below, ATen: there
// the packed kernels gain 1.1-1.4x per layer (bench_train's BM_LinearTrain, 80 rows), and the
// golden 30-step learning curve, which amplifies any change of rounding (its deviation from the
// reference grew 2-10x per step over the first steps), kept a wider margin (BENCHMARKS.md,
// "Training Linear layers on the packed kernels").
constexpr int64_t kTrainMinRows = 128;

// at::linear(x, w, b): through the packed kernel with `packed` (a pack of w, e.g.
// WeightPacks::find(w)) when it is not null and packed_linear_applies(); through linear_train()
// when autograd is needed, linear_train_applies() and x has at least kTrainMinRows rows.
// Threads: the rows are split over torch's threads.
torch::Tensor packed_linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b,
                            const kernels::PackedB* packed);

// torch::nn::Linear with the same parameters and state-dict names whose forward takes the packed
// kernel once prepared; `->as<torch::nn::Linear>()` still finds it.
class PackedLinearImpl : public torch::nn::LinearImpl, public InferencePacked {
 public:
  using torch::nn::LinearImpl::LinearImpl;
  torch::Tensor forward(const torch::Tensor& input);
  // The pack of `weight`, or nullptr (not prepared, or the weight changed since).
  const kernels::PackedB* packed() const { return packs_.find(weight); }

  void train(bool on = true) override;
  void pack_weights(kernels::KernelIsa isa) override { packs_.pack(weight, isa); }
  void drop_packs() override { packs_.clear(); }
  int64_t pack_count() const override { return packs_.size(); }

 private:
  WeightPacks packs_;
};
TORCH_MODULE(PackedLinear);

}  // namespace jp::models
