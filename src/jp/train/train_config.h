// The configuration of a training run (`jointpred train --config FILE --set key=value`): model,
// loss, optimisation, data and run settings as typed fields with defaults; configs/*.yaml hold
// the paper's and the quick CPU set-ups. Every field is registered once (register_fields), so
// files, overrides, dumps and checkpoints all use the same keys.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "jp/core/config_registry.h"
#include "jp/core/enum_names.h"
#include "jp/core/status.h"
#include "jp/losses/simpl_loss.h"
#include "jp/losses/training_loss.h"
#include "jp/models/model_config.h"
#include "jp/models/model_factory.h"
#include "jp/models/precision.h"
#include "jp/models/simpl_options.h"

namespace jp::train {

// The learning-rate schedules (lr_schedule.h): the paper's step, the reference's PolylineLR.
enum class ScheduleKind { kStep, kPolyline };
inline constexpr EnumName<ScheduleKind> kScheduleKindNames[] = {
    {ScheduleKind::kStep, "step"}, {ScheduleKind::kPolyline, "polyline"}};
inline const char* to_string(ScheduleKind kind) {
  return enum_name<ScheduleKind>(kScheduleKindNames, kind);
}

struct OptimConfig {
  double lr = 1e-3;                 // learning rate of the `step` schedule before the decay
  ScheduleKind schedule = ScheduleKind::kStep;  // step: lr, then lr_decayed from decay_epoch
  int64_t decay_epoch = 40;         // first epoch at lr_decayed (step)
  double lr_decayed = 1e-4;         // learning rate from decay_epoch on (step)
  std::vector<double> polyline_epochs = {0, 5, 35, 40};       // reference PolylineLR milestones
  std::vector<double> polyline_values = {1e-4, 1e-3, 1e-3, 1e-4};  // ... and values
  double grad_clip_norm = 0.0;      // clip the global gradient norm to this; 0: off
  double beta1 = 0.9;               // Adam
  double beta2 = 0.999;             // Adam
  double eps = 1e-8;                // Adam
  double weight_decay = 0.0;        // Adam

  void register_fields(ConfigRegistry& registry);  // its `optim.*` keys, with their checks
};

struct DataConfig {
  bool augment = true;              // reference vertical flip on training scenes
  double flip_probability = 0.3;    // its probability per scene
  bool drop_last = true;            // drop the last incomplete training batch (reference)
  int64_t max_train_scenes = 0;     // use only the first N training scenes; 0: all
  int64_t max_val_scenes = 0;       // use only the first N validation scenes; 0: all
  bool validate = true;             // false: trained without validation on purpose (--no-val)

  void register_fields(ConfigRegistry& registry);  // its `data.*` keys, with their checks
};

struct RunConfig {
  int64_t epochs = 50;              // epochs to train
  int64_t batch_size = 16;          // scenes per batch (per rank in data-parallel training)
  int64_t accumulate = 1;           // batches per optimizer step; the global batch of a step is
                                    // batch_size x accumulate x ranks scenes
  int64_t val_batch_size = 16;      // scenes per validation batch
  int64_t val_every = 1;            // validate every N epochs (and after the last)
  uint64_t seed = 42;               // shuffling, dropout, augmentation, initialisation
  std::string device = "cpu";       // cpu | cuda | cuda:N
  int threads = 1;                  // torch intra-op + OpenBLAS threads; 0: all cores (threads.h)
  int workers = 1;                  // loader threads collating batches ahead (0: in the loop)
  models::Precision precision = models::Precision::kFp32;  // bf16: autocast of forward and loss

  void register_fields(ConfigRegistry& registry);  // its `run.*` keys, with their checks
};

// Warm start (`train --init FILE [--init-partial]`): the weights a new run starts from.
struct InitConfig {
  std::string checkpoint;  // empty: the seeded initialisation
  bool partial = false;    // copy the tensors that match by name and shape only
  std::string sha256;      // of the file when the run started (recorded, checked at start)

  void register_fields(ConfigRegistry& registry);  // its `init.*` keys, with their checks
};

struct TrainConfig {
  models::ModelConfig model;  // model.* (models/model_config.h)
  InitConfig init;
  losses::LossConfig loss;    // loss.* (losses/training_loss.h)
  OptimConfig optim;
  DataConfig data;
  RunConfig run;

  // Registers every field (pointers into *this).
  void register_fields(ConfigRegistry& registry);
  // Names the first bad field.
  Status validate() const;
  models::SimplOptions simpl_options() const;
  // Trained to predict joint worlds directly (scene loss or ELBO): its worlds are its K modes
  // with the scene probabilities, not a recombination of marginals.
  bool joint() const { return loss.kind != models::LossKind::kSimpl; }
};

// Defaults, then `file` (if not empty), then the overrides in order; validated.
Expected<TrainConfig> load_train_config(const std::string& file,
                                        const std::vector<std::string>& overrides);
// Defaults, then each file in order (a base config and overlays, e.g. a CPU-scale study), then
// the overrides; validated.
Expected<TrainConfig> load_train_config_layers(const std::vector<std::string>& files,
                                               const std::vector<std::string>& overrides);
// Same from YAML text (e.g. the text stored in a checkpoint).
Expected<TrainConfig> load_train_config_text(const std::string& text, const std::string& source,
                                             const std::vector<std::string>& overrides);
std::string dump_train_config(const TrainConfig& config);

// Keys a resumed run may change (--set on --resume): how long and where it runs, how it
// validates. Every other key defines the run (model, loss, optimizer, data, seed, batches).
bool resumable_key(const std::string& key);
const std::vector<std::string>& resumable_keys();
// The first key outside resumable_key() whose values differ, as "key: a vs b"; empty when the
// two configurations define the same run.
std::string first_identity_difference(const TrainConfig& a, const TrainConfig& b);
// The configuration's identity hash: FNV-1a of every identity key and value (what a resume
// must keep; recorded in config.yaml's header and checked against the checkpoint).
uint64_t config_identity_hash(const TrainConfig& config);

}  // namespace jp::train
