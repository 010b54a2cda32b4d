// Checkpoints: the SIMPL reference format (read + write), plain {name: tensor} .pt files (read +
// write), and our own training checkpoints (the jointpred checkpoint record, write + read). All
// of them are torch.save zip archives (format/torch_archive.h), so Python's torch.load can open
// ours too; reading one never executes code from it (format/pickle.h). Applying an optimizer
// state to a torch::optim::Adam is the trainer's (train/optimizer_state.h).
#pragma once

#include <torch/nn/module.h>
#include <torch/types.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "jp/core/status.h"

namespace jp::serialize {

// Ordered name -> tensor, like nn.Module.state_dict().
using StateDict = std::vector<std::pair<std::string, torch::Tensor>>;

// torch.optim.Adam.state_dict(), typed. Parameter indices count over the groups in order
// (for SIMPL: the 240 parameters in registration order, simpl-spec.md §3).
struct AdamParamGroup {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 0.0;
  bool amsgrad = false;
  std::optional<double> initial_lr;  // set by torch LR schedulers
  std::vector<int64_t> params;       // parameter indices
};

struct AdamParamState {
  int64_t step = 0;
  torch::Tensor exp_avg;         // like the parameter
  torch::Tensor exp_avg_sq;      // like the parameter
  torch::Tensor max_exp_avg_sq;  // like the parameter; undefined unless amsgrad
};

struct AdamState {
  std::vector<AdamParamGroup> param_groups;
  std::map<int64_t, AdamParamState> state;  // by parameter index; absent before the first step
};

// State of an epoch-stepped LR schedule (e.g. the reference's PolylineLR).
struct LrScheduleState {
  std::string name;             // schedule kind, checked by the schedule on restore
  int64_t last_epoch = -1;      // index of the last completed step
  std::vector<double> last_lr;  // per parameter group
};

// What the reference's save_ckpt writes: {epoch, state_dict, opt_state}.
struct ReferenceCheckpoint {
  int64_t epoch = 0;
  StateDict state_dict;
  AdamState opt_state;
};

// Our training checkpoint.
struct TrainingCheckpoint {
  int64_t epoch = 0;          // epochs completed
  std::string config_text;    // the full run configuration as text
  StateDict model;            // parameters then buffers
  AdamState optimizer;
  LrScheduleState lr_schedule;
};

// ---- reading reference files ----

// A checkpoint written by the SIMPL reference's save_ckpt (torch zip archive, `state_dict` an
// OrderedDict, `opt_state` an Adam state dict).
Expected<ReferenceCheckpoint> read_reference_checkpoint(const std::filesystem::path& path);

// The state dict of a reference checkpoint (key `state_dict`) or of a plain {name: tensor} file.
Expected<StateDict> read_state_dict_file(const std::filesystem::path& path);

// ---- writing files the Python reference loads (`jointpred export`) ----

// {epoch, state_dict (an OrderedDict), opt_state (torch.optim.Adam.state_dict())}, as the
// reference's save_ckpt writes it: its own `torch.load` + `load_state_dict` calls read it.
// Written atomically.
Status save_reference_checkpoint(const std::filesystem::path& path,
                                 const ReferenceCheckpoint& checkpoint);
// A plain {name: tensor} OrderedDict (what `torch.save(model.state_dict(), path)` writes).
Status save_state_dict_file(const std::filesystem::path& path, const StateDict& state);

// ---- module / optimizer mapping ----

// Parameters then buffers of `module`, by their registered names, in registration order.
StateDict module_state_dict(const torch::nn::Module& module);

// Copies `state` into the module's parameters and buffers by name (strict). On any mismatch
// nothing is copied and the error names the keys: "<source>: missing keys: a, b; unexpected
// keys: c; shape mismatch: d (file [128, 5], model [128, 6])".
Status load_state_dict(torch::nn::Module& module, const StateDict& state,
                       const std::string& source);

// Reads a reference checkpoint's weights into `module` (strict, as load_state_dict).
Status load_reference_checkpoint(const std::filesystem::path& path, torch::nn::Module& module);

// ---- our format ----

inline constexpr const char* kCheckpointFormat = "jointpred.checkpoint";
inline constexpr int64_t kCheckpointVersion = 1;

// Written atomically (temporary file, then rename): a crash never leaves a partial checkpoint.
Status save_checkpoint(const std::filesystem::path& path, const TrainingCheckpoint& checkpoint);
Expected<TrainingCheckpoint> load_checkpoint(const std::filesystem::path& path);

// ---- any of the three ----

// The model weights of a jointpred checkpoint, a SIMPL reference .ckpt or a plain {name: tensor}
// .pt; the error names the file and why it is none of them.
Expected<StateDict> read_model_weights(const std::filesystem::path& path);

}  // namespace jp::serialize
