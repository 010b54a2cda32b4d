#include "jp/train/train_config.h"

#include <algorithm>
#include <cmath>

#include "jp/av2/types.h"
#include "jp/core/check.h"
#include "jp/core/hash.h"
#include "jp/models/device.h"
#include "jp/models/precision.h"
#include "jp/train/embedded_configs.h"

namespace jp::train {

namespace {

constexpr int64_t kMaxScenes = int64_t{1} << 40;

Status unit_interval(const double& v) {
  if (v >= 0 && v < 1) return {};
  return Error("must be in [0, 1), got " + format_config_number(v));
}

}  // namespace

void TrainConfig::register_fields(ConfigRegistry& r) {
  model.register_fields(r);
  loss.register_fields(r);
  optim.register_fields(r);
  data.register_fields(r);
  init.register_fields(r);
  run.register_fields(r);
}

void OptimConfig::register_fields(ConfigRegistry& r) {
  OptimConfig& optim = *this;
  r.add("optim.lr", "learning rate before the decay (step schedule)", &optim.lr).greater_than(0.0);
  r.add_enum<ScheduleKind>("optim.schedule", "learning-rate schedule", &optim.schedule,
                           kScheduleKindNames);
  r.add("optim.decay_epoch", "first epoch at lr_decayed (step)", &optim.decay_epoch).in(0, 1000000);
  r.add("optim.lr_decayed", "learning rate after the decay (step)", &optim.lr_decayed)
      .greater_than(0.0);
  r.add("optim.polyline_epochs", "PolylineLR milestones", &optim.polyline_epochs);
  r.add("optim.polyline_values", "PolylineLR values", &optim.polyline_values);
  r.add("optim.grad_clip_norm", "global gradient-norm clip, 0 = off", &optim.grad_clip_norm)
      .at_least(0.0);
  r.add("optim.beta1", "Adam beta1", &optim.beta1).check(unit_interval);
  r.add("optim.beta2", "Adam beta2", &optim.beta2).check(unit_interval);
  r.add("optim.eps", "Adam eps", &optim.eps).greater_than(0.0);
  r.add("optim.weight_decay", "Adam weight decay", &optim.weight_decay).at_least(0.0);
}

void DataConfig::register_fields(ConfigRegistry& r) {
  DataConfig& data = *this;
  r.add("data.augment", "vertical-flip augmentation", &data.augment);
  r.add("data.flip_probability", "flip probability per scene", &data.flip_probability).in(0.0, 1.0);
  r.add("data.drop_last", "drop the last incomplete training batch", &data.drop_last);
  r.add("data.max_train_scenes", "first N training scenes only, 0 = all", &data.max_train_scenes)
      .in(0, kMaxScenes);
  r.add("data.max_val_scenes", "first N validation scenes only, 0 = all", &data.max_val_scenes)
      .in(0, kMaxScenes);
  r.add("data.validate", "validate (false: train --no-val, no best.ckpt)", &data.validate);
}

void InitConfig::register_fields(ConfigRegistry& r) {
  InitConfig& init = *this;
  r.add("init.checkpoint", "warm start: weights of this checkpoint (jointpred, SIMPL .ckpt, plain .pt)",
        &init.checkpoint);
  r.add("init.partial", "warm start: only the tensors whose name and shape match", &init.partial);
  r.add("init.sha256", "warm start: SHA-256 of the checkpoint file", &init.sha256);
}

void RunConfig::register_fields(ConfigRegistry& r) {
  RunConfig& run = *this;
  r.add("run.epochs", "epochs", &run.epochs).in(1, 1000000);
  r.add("run.batch_size", "scenes per training batch (per rank)", &run.batch_size).in(1, 65536);
  r.add("run.accumulate", "batches per optimizer step (gradient accumulation)", &run.accumulate)
      .in(1, 65536);
  r.add("run.val_batch_size", "scenes per validation batch", &run.val_batch_size).in(1, 65536);
  r.add("run.val_every", "validate every N epochs", &run.val_every).in(1, 1000000);
  r.add("run.seed", "random seed", &run.seed);
  // The spelling only: whether the device is there is checked where a run starts.
  r.add("run.device", "cpu | cuda | cuda:N", &run.device).check([](const std::string& d) -> Status {
    if (auto device = models::parse_device_name(d); !device) return Error(": " + device.error());
    return {};
  });
  r.add("run.threads", "torch + OpenBLAS threads (default 1; 0 = all cores)", &run.threads)
      .in(0, 1024);
  r.add("run.workers", "loader threads collating batches ahead of the step (0 = none)",
        &run.workers)
      .in(0, 64);
  r.add_enum<models::Precision>(
      "run.precision", "precision (bf16: autocast of forward and loss, fp32 weights, Adam)",
      &run.precision,
      models::kPrecisionNames)
      .check([](models::Precision precision) -> Status {
        if (auto available = models::check_precision_available(precision); !available) {
          return Error(": " + available.message());
        }
        return {};
      });
}

Status TrainConfig::validate() const {
  // The model's keys first, named as in the configuration, before any layer is built; then
  // every other key's own checks (register_fields), then what involves several keys.
  JP_RETURN_IF_ERROR(model.validate());
  TrainConfig copy = *this;
  ConfigRegistry registry;
  copy.register_fields(registry);
  JP_RETURN_IF_ERROR(registry.validate());
  if (init.checkpoint.empty() && (init.partial || !init.sha256.empty())) {
    return Error("init.partial and init.sha256 need init.checkpoint (train --init FILE)");
  }
  JP_RETURN_IF_ERROR(models::check_loss_kind(model, loss.kind));
  JP_RETURN_IF_ERROR(loss.validate());
  if (optim.schedule == ScheduleKind::kPolyline) {
    if (optim.polyline_epochs.size() < 2 ||
        optim.polyline_epochs.size() != optim.polyline_values.size()) {
      return Error("optim.polyline_epochs and optim.polyline_values need the same length >= 2");
    }
    for (size_t i = 1; i < optim.polyline_epochs.size(); ++i) {
      if (!(optim.polyline_epochs[i] > optim.polyline_epochs[i - 1])) {
        return Error("optim.polyline_epochs must increase");
      }
    }
    for (double v : optim.polyline_values) {
      if (!(v > 0)) return Error("optim.polyline_values must be > 0");
    }
  }
  return {};
}

models::SimplOptions TrainConfig::simpl_options() const { return model.simpl_options(); }

Expected<TrainConfig> load_train_config(const std::string& file,
                                        const std::vector<std::string>& overrides) {
  TrainConfig config;
  ConfigRegistry registry;
  config.register_fields(registry);
  std::string source = "config";
  if (!file.empty()) {
    JP_ASSIGN_OR_RETURN(const ConfigSource resolved, resolve_config(file));
    JP_RETURN_IF_ERROR(registry.load_yaml_text(resolved.text, resolved.name));
    source = resolved.name;
  }
  for (const auto& assignment : overrides) JP_RETURN_IF_ERROR(registry.set_assignment(assignment));
  const Status valid = config.validate();
  if (!valid) return Error(source + ": " + valid.message());
  return config;
}

Expected<TrainConfig> load_train_config_layers(const std::vector<std::string>& files,
                                               const std::vector<std::string>& overrides) {
  TrainConfig config;
  ConfigRegistry registry;
  config.register_fields(registry);
  std::string source = "config";
  for (const auto& file : files) {
    JP_ASSIGN_OR_RETURN(const ConfigSource resolved, resolve_config(file));
    JP_RETURN_IF_ERROR(registry.load_yaml_text(resolved.text, resolved.name));
    if (source == "config") source = resolved.name;
  }
  for (const auto& assignment : overrides) JP_RETURN_IF_ERROR(registry.set_assignment(assignment));
  const Status valid = config.validate();
  if (!valid) return Error(source + ": " + valid.message());
  return config;
}

Expected<TrainConfig> load_train_config_text(const std::string& text, const std::string& source,
                                             const std::vector<std::string>& overrides) {
  TrainConfig config;
  ConfigRegistry registry;
  config.register_fields(registry);
  JP_RETURN_IF_ERROR(registry.load_yaml_text(text, source));
  for (const auto& assignment : overrides) JP_RETURN_IF_ERROR(registry.set_assignment(assignment));
  const Status valid = config.validate();
  if (!valid) return Error(source + ": " + valid.message());
  return config;
}

const std::vector<std::string>& resumable_keys() {
  static const std::vector<std::string> keys = {"run.epochs",   "run.threads",
                                                "run.device",   "run.workers",
                                                "run.val_every", "run.val_batch_size",
                                                "model.fusion_path"};
  return keys;
}

bool resumable_key(const std::string& key) {
  const auto& keys = resumable_keys();
  return std::find(keys.begin(), keys.end(), key) != keys.end();
}

namespace {

std::vector<std::pair<std::string, std::string>> identity_fields(const TrainConfig& config) {
  TrainConfig copy = config;
  ConfigRegistry registry;
  copy.register_fields(registry);
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& key : registry.keys()) {
    if (!resumable_key(key)) out.emplace_back(key, registry.get(key).value());
  }
  return out;
}

}  // namespace

std::string first_identity_difference(const TrainConfig& a, const TrainConfig& b) {
  const auto fa = identity_fields(a), fb = identity_fields(b);
  for (size_t i = 0; i < fa.size() && i < fb.size(); ++i) {
    if (fa[i].second != fb[i].second) {
      return fa[i].first + ": " + fa[i].second + " vs " + fb[i].second;
    }
  }
  return "";
}

uint64_t config_identity_hash(const TrainConfig& config) {
  std::string text;
  for (const auto& [key, value] : identity_fields(config)) text += key + "=" + value + "\n";
  return fnv1a(text);
}

std::string dump_train_config(const TrainConfig& config) {
  TrainConfig copy = config;
  ConfigRegistry registry;
  copy.register_fields(registry);
  return registry.dump_yaml();
}

}  // namespace jp::train
