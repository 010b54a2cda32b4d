// One step of a torch::optim::Adam in one pass over the elements of all parameters (split over
// torch's threads as one range; the result does not depend on the thread count): exactly
// Adam::step()'s update (L2 weight decay added to the gradient, bias corrections, eps outside the
// square root) with the optimizer's own state tensors, so that checkpoints, resumes and the state's
// export see the same optimizer. LibTorch's step runs about eight elementwise passes and as many
// ATen calls per parameter; SIMPL has 240 parameters (2.65 M floats at D = 128), and that step took
// 6-7 ms of a 73 ms training step of one 16/64 scene at one thread.
#pragma once

#include <torch/optim/adam.h>

namespace jp::train {

// Updates every parameter with a gradient; parameters without one are skipped, as Adam does.
// Falls back to optimizer.step() when a parameter or gradient is not a dense contiguous CPU float
// tensor, or a group uses amsgrad.
void adam_step(torch::optim::Adam& optimizer);

}  // namespace jp::train
