// What an epoch adds up, by name: the loss terms of the training steps and the scene-weighted
// loss terms and metrics of validation. Each sum is a struct with `+=` and a flat form (a fixed
// order of doubles), so that the ranks of a data-parallel run reduce all of it in one
// all-reduce of one flat tensor, and the record of the epoch (eval::RunRecord) takes its means
// from the names.
#pragma once

#include <torch/types.h>

#include <array>
#include <cstddef>
#include <span>

#include "jp/eval/run_record.h"
#include "jp/losses/simpl_loss.h"
#include "jp/train/simpl_evaluator.h"

namespace jp::train {

// The five terms of losses::LossTerms as numbers.
struct LossSums {
  static constexpr size_t kFlatSize = 5;  // loss, cls, reg, yaw, kl

  double loss = 0, cls = 0, reg = 0, yaw = 0;
  double kl = 0;  // beta * KL (ELBO runs)

  LossSums& operator+=(const LossSums& other);
  LossSums scaled(double factor) const;    // every term times factor
  LossSums mean_over(double count) const;  // every term divided by count
  std::array<double, kFlatSize> to_flat() const;
  static LossSums from_flat(std::span<const double> flat);  // kFlatSize values
  // The terms of one batch (host values).
  static LossSums of(const losses::LossTerms& terms);
  // The terms of one batch as a flat tensor in to_flat's order: [kFlatSize] f32 on the host,
  // detached (the training step sums them in float32 and reduces them with the gradients).
  static torch::Tensor flat_tensor(const losses::LossTerms& terms);
};

// An epoch's training steps: each step adds the scene-weighted mean of its batches' terms (so
// the epoch's means are the sums over the number of steps) and the scenes it trained.
struct TrainSums {
  static constexpr size_t kFlatSize = LossSums::kFlatSize + 1;  // the loss terms, scenes

  LossSums loss;
  double scenes = 0;

  TrainSums& operator+=(const TrainSums& other);
  std::array<double, kFlatSize> to_flat() const;
  static TrainSums from_flat(std::span<const double> flat);  // kFlatSize values
  // A step's [kFlatSize] f32 host tensor (one rank's share, before the all-reduce) from it.
  static TrainSums from_flat_tensor(const torch::Tensor& flat);
  // One batch's share of a step as a [kFlatSize] f32 host tensor: its loss terms times `weight`
  // (its share of the step's scenes) and its scene count.
  static torch::Tensor flat_tensor(const losses::LossTerms& terms, double weight, int64_t scenes);

  // The epoch's train_* means over `num_steps` and train_scenes, into `record`.
  void write_means(int64_t num_steps, eval::RunRecord* record) const;
};

// Validation batches: loss terms weighted by the batch's scenes, the evaluator's metrics
// weighted by the scenes they averaged.
struct ValidationSums {
  static constexpr size_t kFlatSize = LossSums::kFlatSize + 1 + 8 + 1;

  LossSums loss;                        // sum of (batch mean x batch scenes)
  double scenes = 0;                    // scenes of the batches
  eval::ValidationMetrics metric_sums;  // sum of (batch mean x metric scenes); num_scenes unused
  double metric_scenes = 0;             // scenes the evaluator scored

  ValidationSums& operator+=(const ValidationSums& other);
  std::array<double, kFlatSize> to_flat() const;
  static ValidationSums from_flat(std::span<const double> flat);  // kFlatSize values
  // One batch of `scenes` scenes: its mean loss terms and the evaluator's means.
  static ValidationSums of_batch(const LossSums& mean_terms, int64_t scenes,
                                 const SimplEvalMetrics& metrics);

  // The val_* means and metrics into `record` (validated); metrics stay 0 without scored scenes.
  void write_means(eval::RunRecord* record) const;
};

}  // namespace jp::train
