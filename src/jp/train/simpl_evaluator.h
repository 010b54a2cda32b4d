// SIMPL's own training-time evaluator (simpl-spec.md §4, `utils/evaluator.py` with the
// Argoverse-1 displacement functions): focal agent only, K = 1 and K = 6, miss threshold 2 m.
// The trainer selects its best checkpoint on brier_fde_k like the reference. The AV2 challenge
// metrics (multi-world and single-agent) live in jp::eval.
#pragma once

#include <torch/types.h>

#include <cstdint>

#include "jp/data/scene_targets.h"
#include "jp/eval/run_record.h"
#include "jp/models/model_output.h"

namespace jp::train {

// The evaluator's numbers are the record's validation metrics (eval/run_record.h).
using SimplEvalMetrics = eval::ValidationMetrics;

struct SimplEvaluatorOptions {
  int64_t k = 6;             // modes kept for the *_k metrics (top by probability)
  double miss_threshold_m = 2.0;
};

// Per scene of the batch: the focal agent (scene row 0), its modes sorted by probability (stable,
// descending), the top K renormalised; minFDE at the last horizon step (first mode on ties),
// minADE of that mode, MR = minFDE > threshold, brier = minFDE + (1 - p_best)^2. Scenes without
// future ground truth are skipped. Returns the means.
SimplEvalMetrics evaluate_simpl(const models::ModelOutput& output,
                                const data::SceneTargets& targets,
                                const SimplEvaluatorOptions& options = {});

}  // namespace jp::train
