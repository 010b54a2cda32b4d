// Linked into every test executable that uses LibTorch (jp_add_test ... TORCH): the process
// starts with LibTorch's global generator at one seed. LibTorch seeds that generator
// nondeterministically in every process, so a test that builds a module (whose initial weights
// come from the generator) before seeding would draw other weights in every run, and a tolerance
// that holds for most draws would fail now and then (ActorNetTrainKernelsTest did, in 2 of 12 runs
// under load). Tests that seed for themselves are unaffected.
#include <torch/torch.h>

namespace {

const bool kSeeded = [] {
  torch::manual_seed(0);
  return true;
}();

}  // namespace
