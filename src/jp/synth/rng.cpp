#include "jp/synth/rng.h"

#include <cmath>

#include "jp/core/check.h"

namespace jp::synth {

namespace {
inline uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
}  // namespace

uint64_t mix64(uint64_t value) {
  value += 0x9e3779b97f4a7c15ULL;
  value = (value ^ (value >> 30)) * 0xbf58476d1ce4e5b9ULL;
  value = (value ^ (value >> 27)) * 0x94d049bb133111ebULL;
  return value ^ (value >> 31);
}

uint64_t hash_combine(uint64_t seed, uint64_t value) {
  return mix64(seed ^ (mix64(value) + 0x632be59bd9b4e019ULL + (seed << 6) + (seed >> 2)));
}

Rng::Rng(uint64_t seed) {
  uint64_t x = seed;
  for (auto& word : state_) {
    x = mix64(x);
    word = x;
  }
  if ((state_[0] | state_[1] | state_[2] | state_[3]) == 0) state_[0] = 1;
}

uint64_t Rng::next_u64() {
  const uint64_t result = rotl(state_[1] * 5, 7) * 9;
  const uint64_t t = state_[1] << 17;
  state_[2] ^= state_[0];
  state_[3] ^= state_[1];
  state_[1] ^= state_[2];
  state_[0] ^= state_[3];
  state_[2] ^= t;
  state_[3] = rotl(state_[3], 45);
  return result;
}

double Rng::uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

int Rng::uniform_int(int lo, int hi) {
  JP_CHECK(hi >= lo, "uniform_int: empty range [", lo, ", ", hi, "]");
  const uint64_t span = static_cast<uint64_t>(static_cast<int64_t>(hi) - lo) + 1;
  JP_CHECK(span <= (uint64_t{1} << 32), "uniform_int: range too large");
  // Multiply-shift on 32 random bits (Lemire); the bias for the small spans used is negligible.
  const uint64_t bits = next_u64() >> 32;
  return lo + static_cast<int>((bits * span) >> 32);
}

double Rng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u = 0.0;
  double v = 0.0;
  double s = 0.0;
  do {
    u = 2.0 * uniform() - 1.0;
    v = 2.0 * uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double factor = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = v * factor;
  has_spare_ = true;
  return u * factor;
}

double Rng::clamped_normal(double mean, double stddev, double lo, double hi) {
  const double value = normal(mean, stddev);
  return value < lo ? lo : (value > hi ? hi : value);
}

double Rng::exponential(double mean) { return -mean * std::log(1.0 - uniform()); }

size_t Rng::weighted_index(std::span<const double> weights) {
  JP_CHECK(!weights.empty(), "weighted_index: no weights");
  double total = 0.0;
  for (double w : weights) total += w;
  JP_CHECK(total > 0.0, "weighted_index: weights sum to zero");
  double target = uniform() * total;
  for (size_t i = 0; i < weights.size(); ++i) {
    target -= weights[i];
    if (target < 0.0) return i;
  }
  for (size_t i = weights.size(); i-- > 0;) {
    if (weights[i] > 0.0) return i;
  }
  return 0;
}

Rng Rng::fork(uint64_t stream) const {
  return Rng(hash_combine(state_[0] ^ rotl(state_[2], 17), stream));
}

}  // namespace jp::synth
