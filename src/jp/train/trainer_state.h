// The trainer's state, shared by its two translation units: trainer_setup.cpp (create: device,
// threads, data, model, optimizer, warm start, resume) and trainer.cpp (the loop). Private to
// train/.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "jp/data/scene_dataset.h"
#include "jp/models/precision.h"
#include "jp/train/lr_schedule.h"
#include "jp/train/trainer.h"

namespace jp::train {

struct Trainer::State {
  torch::Device device{torch::kCPU};
  models::Precision precision = models::Precision::kFp32;
  std::shared_ptr<models::MotionModelImpl> model;
  std::unique_ptr<torch::optim::Adam> optimizer;
  std::unique_ptr<LrSchedule> schedule;
  std::optional<data::SceneDataset> train;
  std::optional<data::SceneDataset> val;
  std::vector<int64_t> train_indices;  // usable training scenes (max_train_scenes)
  std::vector<int64_t> val_indices;
  std::string config_text;
  int64_t start_epoch = 0;
  std::optional<double> best_value;
  std::shared_ptr<Communicator> comm;  // null: a single process
  int rank = 0, world_size = 1;
};

}  // namespace jp::train
