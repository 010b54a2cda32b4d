#include "jp/train/lr_schedule.h"

namespace jp::train {

LrSchedule::LrSchedule(const OptimConfig& config)
    : kind_(config.schedule),
      lr_(config.lr),
      lr_decayed_(config.lr_decayed),
      decay_epoch_(config.decay_epoch),
      epochs_(config.polyline_epochs),
      values_(config.polyline_values) {}

double LrSchedule::lr(int64_t epoch) const {
  if (kind_ == ScheduleKind::kStep) return epoch < decay_epoch_ ? lr_ : lr_decayed_;
  const double e = static_cast<double>(epoch);
  if (e <= epochs_.front()) return values_.front();
  for (size_t i = 0; i + 1 < epochs_.size(); ++i) {
    if (e < epochs_[i + 1]) {
      const double t = (e - epochs_[i]) / (epochs_[i + 1] - epochs_[i]);
      return values_[i] + t * (values_[i + 1] - values_[i]);
    }
  }
  return values_.back();
}

}  // namespace jp::train
