#include "jp/train/train_config.h"

#include <cmath>

#include "jp/av2/types.h"
#include "jp/core/check.h"
#include "jp/core/hash.h"
#include "jp/models/precision.h"
#include "jp/train/embedded_configs.h"

namespace jp::train {

void TrainConfig::register_fields(ConfigRegistry& r) {
  model.register_fields(r);

  models::register_loss_kind(r, &loss_kind);
  r.add("loss.lambda_reg", "scene loss: regression weight", &scene_loss.lambda_reg);
  r.add("loss.lambda_cls", "scene loss: classification weight", &scene_loss.lambda_cls);
  r.add("loss.beta", "ELBO: weight of the KL term", &beta);
  r.add("loss.scored_only", "train on the scored actors only (every loss: SIMPL's TRAIN_MASK, the scene regression, the ELBO)",
        &scene_loss.scored_only);
  r.add("loss.cls_coef", "classification weight", &loss.cls_coef);
  r.add("loss.reg_coef", "regression weight", &loss.reg_coef);
  r.add("loss.yaw_coef", "yaw weight", &loss.yaw_coef);
  r.add("loss.margin", "classification hinge margin", &loss.margin);
  r.add("loss.cls_th_m", "no classification when the best mode misses by this", &loss.cls_th_m);
  r.add("loss.cls_ignore_m", "modes this close to the best are not pushed down", &loss.cls_ignore_m);
  r.add("loss.yaw_loss", "add the yaw term", &loss.yaw_loss);

  r.add("optim.lr", "learning rate before the decay (step schedule)", &optim.lr);
  r.add_choice("optim.schedule", "learning-rate schedule", &optim.schedule, {"step", "polyline"});
  r.add("optim.decay_epoch", "first epoch at lr_decayed (step)", &optim.decay_epoch);
  r.add("optim.lr_decayed", "learning rate after the decay (step)", &optim.lr_decayed);
  r.add("optim.polyline_epochs", "PolylineLR milestones", &optim.polyline_epochs);
  r.add("optim.polyline_values", "PolylineLR values", &optim.polyline_values);
  r.add("optim.grad_clip_norm", "global gradient-norm clip, 0 = off", &optim.grad_clip_norm);
  r.add("optim.beta1", "Adam beta1", &optim.beta1);
  r.add("optim.beta2", "Adam beta2", &optim.beta2);
  r.add("optim.eps", "Adam eps", &optim.eps);
  r.add("optim.weight_decay", "Adam weight decay", &optim.weight_decay);

  r.add("data.augment", "vertical-flip augmentation", &data.augment);
  r.add("data.flip_probability", "flip probability per scene", &data.flip_probability);
  r.add("data.drop_last", "drop the last incomplete training batch", &data.drop_last);
  r.add("data.max_train_scenes", "first N training scenes only, 0 = all", &data.max_train_scenes);
  r.add("data.max_val_scenes", "first N validation scenes only, 0 = all", &data.max_val_scenes);
  r.add("data.validate", "validate (false: train --no-val, no best.ckpt)", &data.validate);

  r.add("init.checkpoint", "warm start: weights of this checkpoint (jointpred, SIMPL .ckpt, plain .pt)",
        &init.checkpoint);
  r.add("init.partial", "warm start: only the tensors whose name and shape match", &init.partial);
  r.add("init.sha256", "warm start: SHA-256 of the checkpoint file", &init.sha256);

  r.add("run.epochs", "epochs", &run.epochs);
  r.add("run.batch_size", "scenes per training batch (per rank)", &run.batch_size);
  r.add("run.accumulate", "batches per optimizer step (gradient accumulation)", &run.accumulate);
  r.add("run.val_batch_size", "scenes per validation batch", &run.val_batch_size);
  r.add("run.val_every", "validate every N epochs", &run.val_every);
  r.add("run.seed", "random seed", &run.seed);
  r.add("run.device", "cpu | cuda | cuda:N", &run.device);
  r.add("run.threads", "torch + OpenBLAS threads (default 1; 0 = all cores)", &run.threads);
  r.add("run.workers", "loader threads collating batches ahead of the step (0 = none)",
        &run.workers);
  r.add("run.precision", "fp32 | bf16 (bf16 autocast of forward and loss, fp32 weights and Adam)",
        &run.precision);
}

namespace {

Status finite_at_least(const char* key, double value, double lo) {
  if (!std::isfinite(value) || value < lo) {
    return Error(std::string(key) + " must be a finite number >= " + std::to_string(lo));
  }
  return {};
}

}  // namespace

Status TrainConfig::validate() const {
  // The model's keys first, named as in the configuration, before any layer is built.
  JP_RETURN_IF_ERROR(model.validate());
  for (const auto& [key, value] : {std::pair{"loss.lambda_reg", scene_loss.lambda_reg},
                                   {"loss.lambda_cls", scene_loss.lambda_cls},
                                   {"loss.beta", beta},
                                   {"loss.cls_coef", loss.cls_coef},
                                   {"loss.reg_coef", loss.reg_coef},
                                   {"loss.yaw_coef", loss.yaw_coef},
                                   {"loss.margin", loss.margin},
                                   {"loss.cls_th_m", loss.cls_th_m},
                                   {"loss.cls_ignore_m", loss.cls_ignore_m}}) {
    JP_RETURN_IF_ERROR(finite_at_least(key, value, 0.0));
  }
  for (const auto& [key, value] : {std::pair{"optim.lr", optim.lr},
                                   {"optim.lr_decayed", optim.lr_decayed},
                                   {"optim.grad_clip_norm", optim.grad_clip_norm},
                                   {"optim.eps", optim.eps},
                                   {"optim.weight_decay", optim.weight_decay}}) {
    JP_RETURN_IF_ERROR(finite_at_least(key, value, 0.0));
  }
  if (init.checkpoint.empty() && (init.partial || !init.sha256.empty())) {
    return Error("init.partial and init.sha256 need init.checkpoint (train --init FILE)");
  }
  JP_RETURN_IF_ERROR(in_range("run.epochs", run.epochs, 1, 1000000));
  JP_RETURN_IF_ERROR(in_range("run.batch_size", run.batch_size, 1, 65536));
  JP_RETURN_IF_ERROR(in_range("run.accumulate", run.accumulate, 1, 65536));
  JP_RETURN_IF_ERROR(in_range("run.val_batch_size", run.val_batch_size, 1, 65536));
  JP_RETURN_IF_ERROR(in_range("run.val_every", run.val_every, 1, 1000000));
  JP_RETURN_IF_ERROR(in_range("run.threads", run.threads, 0, 1024));
  JP_RETURN_IF_ERROR(in_range("run.workers", run.workers, 0, 64));
  if (auto precision = models::parse_precision(run.precision); !precision) {
    return Error("run.precision: " + precision.error());
  }
  JP_RETURN_IF_ERROR(in_range("optim.decay_epoch", optim.decay_epoch, 0, 1000000));
  JP_RETURN_IF_ERROR(models::check_loss_kind(model, loss_kind));
  JP_RETURN_IF_ERROR(loss_settings().validate());
  if (!(optim.lr > 0)) return Error("optim.lr must be > 0");
  if (!(optim.lr_decayed > 0)) return Error("optim.lr_decayed must be > 0");
  if (optim.decay_epoch < 0) return Error("optim.decay_epoch must be >= 0");
  if (optim.schedule == "polyline") {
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
  if (optim.grad_clip_norm < 0) return Error("optim.grad_clip_norm must be >= 0");
  if (!(optim.beta1 >= 0 && optim.beta1 < 1)) return Error("optim.beta1 must be in [0, 1)");
  if (!(optim.beta2 >= 0 && optim.beta2 < 1)) return Error("optim.beta2 must be in [0, 1)");
  if (!(optim.eps > 0)) return Error("optim.eps must be > 0");
  if (optim.weight_decay < 0) return Error("optim.weight_decay must be >= 0");
  if (!(data.flip_probability >= 0 && data.flip_probability <= 1)) {
    return Error("data.flip_probability must be in [0, 1]");
  }
  if (data.max_train_scenes < 0) return Error("data.max_train_scenes must be >= 0");
  if (data.max_val_scenes < 0) return Error("data.max_val_scenes must be >= 0");
  if (run.epochs < 1) return Error("run.epochs must be >= 1");
  if (run.batch_size < 1) return Error("run.batch_size must be >= 1");
  if (run.accumulate < 1) return Error("run.accumulate must be >= 1");
  if (run.val_batch_size < 1) return Error("run.val_batch_size must be >= 1");
  if (run.val_every < 1) return Error("run.val_every must be >= 1");
  if (run.threads < 0) return Error("run.threads must be >= 0");
  if (run.device != "cpu" && run.device.rfind("cuda", 0) != 0) {
    return Error("run.device must be cpu, cuda or cuda:N, not '" + run.device + "'");
  }
  return {};
}

models::SimplOptions TrainConfig::simpl_options() const { return model.simpl_options(); }

models::ModelSpec TrainConfig::model_spec() const { return model.spec(); }

losses::LossSettings TrainConfig::loss_settings() const {
  losses::LossSettings settings;
  settings.kind = losses::parse_loss_kind(loss_kind).value_or(losses::LossKind::kSimpl);
  settings.simpl = loss;
  settings.scene = scene_loss;
  settings.beta = beta;
  return settings;
}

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

bool resumable_key(const std::string& key) {
  return key == "run.epochs" || key == "run.threads" || key == "run.device" ||
         key == "run.workers" || key == "run.val_every" || key == "run.val_batch_size" ||
         key == "model.fusion_path";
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
