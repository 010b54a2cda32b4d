// Inference-time statistics of the paper's Table II: the mean and standard deviation of the
// per-scene time and the least-squares fit T = g0 + ga * N_a + gl * N_l with its R^2.
#pragma once

#include <cstdint>
#include <span>

#include "jp/core/status.h"

namespace jp::eval {

struct TimingSample {
  double num_actors = 0;  // N_a of the scene (model actors)
  double num_lanes = 0;   // N_l (lane tokens)
  double ms = 0;          // inference time of the scene, milliseconds
};

struct TimingFit {
  int64_t num_samples = 0;
  double mean_ms = 0, std_ms = 0;   // std: sample standard deviation (n - 1)
  double g0 = 0, ga = 0, gl = 0;    // ms, ms per actor, ms per lane token
  double r2 = 0;                    // 1 - SS_res / SS_tot (1 when every time is equal and fitted)
};

// Needs at least 3 samples whose (N_a, N_l) are not collinear (else the fit is undetermined:
// an error saying so). Solves the 3 x 3 normal equations in float64 with partial pivoting,
// after centring the regressors (well conditioned for any scale of N).
Expected<TimingFit> fit_timing(std::span<const TimingSample> samples);

}  // namespace jp::eval
