// Epoch-indexed learning-rate schedules, stepped once per epoch before its training loop:
//   step      the paper's: `lr` for epochs < decay_epoch, then `lr_decayed` (1e-3 -> 1e-4 at 40)
//   polyline  the SIMPL reference's PolylineLR (simpl-spec.md §5): piecewise linear in the
//             epoch between milestones, the last value after the last milestone.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "jp/train/train_config.h"

namespace jp::train {

class LrSchedule {
 public:
  explicit LrSchedule(const OptimConfig& config);
  // Learning rate of epoch `epoch` (0-based).
  double lr(int64_t epoch) const;
  ScheduleKind kind() const { return kind_; }

 private:
  ScheduleKind kind_;
  double lr_ = 1e-3, lr_decayed_ = 1e-4;
  int64_t decay_epoch_ = 40;
  std::vector<double> epochs_, values_;
};

}  // namespace jp::train
