#include "jp/data/flip_augmentation.h"

#include "jp/scene/feature_layout.h"

namespace jp::data {

namespace {

// Clone (owned, contiguous) and negate the given indices along `dim` in place on the clone.
torch::Tensor negated(const torch::Tensor& t, int64_t dim, std::initializer_list<int64_t> indices) {
  torch::Tensor out = t.clone(torch::MemoryFormat::Contiguous);
  if (out.numel() == 0) return out;
  for (const int64_t index : indices) out.select(dim, index).neg_();
  return out;
}

void swap_channels(torch::Tensor& t, int64_t dim, int64_t a, int64_t b, int64_t width) {
  if (t.numel() == 0) return;
  torch::Tensor first = t.narrow(dim, a, width).clone();
  t.narrow(dim, a, width).copy_(t.narrow(dim, b, width));
  t.narrow(dim, b, width).copy_(first);
}

uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

}  // namespace

SceneTensors flip_vertical(const SceneTensors& scene, const FlipOptions& options) {
  using namespace scene;
  SceneTensors out = scene;  // metadata and untouched tensors are shared
  out.actor_ctrs = negated(scene.actor_ctrs, 1, {1});
  out.actor_vecs = negated(scene.actor_vecs, 1, {1});
  out.lane_ctrs = negated(scene.lane_ctrs, 1, {1});
  out.lane_vecs = negated(scene.lane_vecs, 1, {1});
  out.actors = negated(scene.actors, 1, {kActorDy, kActorSin, kActorVy});
  out.lanes = negated(scene.lanes, 2, {kLaneCtrY, kLaneVecY});
  swap_channels(out.lanes, 2, kLaneHasLeft, kLaneHasRight, 1);
  if (options.swap_cross_marks) {
    swap_channels(out.lanes, 2, kLaneCrossLeft, kLaneCrossRight, kNumMarkClasses);
  }
  out.pos_fut = negated(scene.pos_fut, 2, {1});
  out.ang_fut = negated(scene.ang_fut, 2, {1});
  out.vel_fut = negated(scene.vel_fut, 2, {1});
  return out;
}

bool flip_decision(uint64_t seed, uint64_t epoch, uint64_t index, double probability) {
  const uint64_t h = splitmix64(splitmix64(splitmix64(seed) ^ epoch) ^ index);
  const double u = static_cast<double>(h >> 11) * 0x1.0p-53;  // uniform in [0, 1)
  return u < probability;
}

}  // namespace jp::data
