// The reference's only training augmentation (simpl-spec.md §1.9): a vertical flip
// y -> -y in the scene frame, applied per sample with probability 0.3.
#pragma once

#include <cstdint>

#include "jp/data/scene_tensors.h"

namespace jp::data {

struct FlipOptions {
  double probability = 0.3;  // random.choices([True, False], weights=[0.3, 0.7])
  // Fix for quirk 8B.1: the reference swaps the `left`/`right` neighbour flags but not
  // `cross_left`/`cross_right`, so flipped samples carry the mark types on the wrong side.
  // false (default) mirrors the reference.
  bool swap_cross_marks = false;
};

// The flipped scene, out of place (inputs may be read-only cache views). Flipped, as in the
// reference (which flips before deriving the inputs; the derived values are identical): the y of
// actor/lane ctrs and vecs, of ACTORS dy and vy, of LANES node ctr/vec y, of the future positions
// and velocities; headings are negated (sin channels); has_left/has_right are swapped. The RPE that
// collate derives from the flipped geometry is the original's with its sine channels negated, bit
// for bit (tested).
// Not touched: orig, rot, masks, types, cross_left/cross_right (unless swap_cross_marks).
SceneTensors flip_vertical(const SceneTensors& scene, const FlipOptions& options = {});

// A deterministic per-sample coin: true with `probability`, from (seed, epoch, index) alone, so
// that inputs and targets of one sample always agree and runs are reproducible.
bool flip_decision(uint64_t seed, uint64_t epoch, uint64_t index, double probability);

}  // namespace jp::data
