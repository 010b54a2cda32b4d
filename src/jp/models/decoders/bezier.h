// Bezier basis matrices of the SIMPL decoder (simpl-spec.md §2.7, §8A.7), built in float64
// as the reference's NumPy code does; cast to float32 they equal the reference's mat_T / mat_Tp.
#pragma once

#include <torch/types.h>

#include <cstdint>

namespace jp::models {

struct BezierBasis {
  torch::Tensor position;    // T  [steps, order + 1] f64: C(n,i) (1-s)^(n-i) s^i
  torch::Tensor derivative;  // Tp [steps, order] f64: n C(n-1,i) (1-s)^(n-1-i) s^i
};

// s = linspace(0, 1, steps) with both ends included (numpy.linspace: s_k = k * (1/(steps-1)),
// last = 1 exactly).
BezierBasis bezier_basis(int64_t order, int64_t steps);

}  // namespace jp::models
