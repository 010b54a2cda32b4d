// A small, portable pseudo-random generator for the synthetic data set.
// std:: distributions differ between standard libraries, so every distribution used by the
// generator lives here: same seed, same numbers, on every platform.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace jp::synth {

// SplitMix64 finaliser: a bijective 64-bit mix, used to derive independent seeds.
uint64_t mix64(uint64_t value);
// Combines values into one seed (order matters).
uint64_t hash_combine(uint64_t seed, uint64_t value);

// xoshiro256** seeded through SplitMix64 (Blackman & Vigna).
class Rng {
 public:
  explicit Rng(uint64_t seed = 0);

  uint64_t next_u64();
  // Uniform in [0, 1) with 53 random bits.
  double uniform();
  // Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [lo, hi] (inclusive; hi >= lo).
  int uniform_int(int lo, int hi);
  bool bernoulli(double p) { return uniform() < p; }
  // Standard normal (Marsaglia polar method; the spare value is cached).
  double normal();
  double normal(double mean, double stddev) { return mean + stddev * normal(); }
  // Normal truncated to [lo, hi] by clamping (cheap; used for parameter jitter).
  double clamped_normal(double mean, double stddev, double lo, double hi);
  // Exponential with the given mean.
  double exponential(double mean);
  // Index drawn with probability proportional to weights (all >= 0, sum > 0).
  size_t weighted_index(std::span<const double> weights);
  // An independent generator for a sub-stream (does not advance this one).
  Rng fork(uint64_t stream) const;

 private:
  uint64_t state_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace jp::synth
