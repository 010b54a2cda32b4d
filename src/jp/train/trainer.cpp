// The training loop: epochs of data-parallel steps (step_plan.h), validation, the run folder's
// files after every epoch (run_folder.h). Trainer::create is in trainer_setup.cpp.
#include "jp/train/trainer.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>

#include "jp/core/check.h"
#include "jp/core/interrupt.h"
#include "jp/core/log.h"
#include "jp/core/progress.h"
#include "jp/data/batch_loader.h"
#include "jp/losses/training_loss.h"
#include "jp/models/model_factory.h"
#include "jp/serialize/checkpoint.h"
#include "jp/train/adam_step.h"
#include "jp/train/epoch_sums.h"
#include "jp/train/optimizer_state.h"
#include "jp/train/simpl_evaluator.h"
#include "jp/train/trainer_state.h"
#include "jp/train/warm_start.h"

namespace jp::train {

namespace {

// The loader of a training or validation pass: run.workers threads; pinned batches for a GPU.
data::LoaderOptions loader_options(const TrainConfig& config, const torch::Device& device) {
  data::LoaderOptions options;
  options.workers = config.run.workers;
  options.collate.pin_memory = device.is_cuda();
  return options;
}

}  // namespace

Trainer::~Trainer() = default;

models::MotionModelImpl& Trainer::model() { return *state_->model; }

bool Trainer::is_rank0() const { return state_->rank == 0; }

Status Trainer::reduce_gradients(torch::Tensor* step_sums) {
  auto& s = *state_;
  if (!s.comm) return {};
  // Every parameter takes part in a fixed order (one without a gradient adds zeros). The step's
  // sums (TrainSums' flat tensor) and a has-gradient flag per parameter ride along in the last
  // bucket; a parameter that got no gradient on any rank gets none after the sum either, so Adam
  // skips it exactly as a single process would (DDP's unused parameters).
  auto params = s.model->parameters();
  std::vector<float> used(params.size(), 0.0f);
  std::vector<torch::Tensor> tensors;
  for (size_t i = 0; i < params.size(); ++i) {
    auto& p = params[i];
    if (p.grad().defined()) {
      used[i] = 1.0f;
    } else {
      p.mutable_grad() = torch::zeros_like(p);
    }
    tensors.push_back(p.grad());
  }
  auto flags = torch::tensor(used).to(step_sums->device());
  tensors.push_back(*step_sums);
  tensors.push_back(flags);
  JP_RETURN_IF_ERROR(s.comm->all_reduce_sum(tensors, "gradient all-reduce"));
  const auto host_flags = flags.to(torch::kCPU);
  const float* any_rank = host_flags.data_ptr<float>();
  for (size_t i = 0; i < params.size(); ++i) {
    if (any_rank[i] == 0.0f) params[i].mutable_grad() = torch::Tensor();
  }
  return {};
}

Expected<EpochRecord> Trainer::train_epoch(int64_t epoch) {
  auto& s = *state_;
  EpochRecord record;
  record.epoch = epoch;
  record.lr = s.schedule->lr(epoch);
  for (auto& group : s.optimizer->param_groups()) {
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(record.lr);
  }
  s.model->train();
  s.train->set_epoch(static_cast<uint64_t>(epoch));

  StepLayout layout;
  layout.batch_size = config_.run.batch_size;
  layout.accumulate = config_.run.accumulate;
  layout.rank = s.rank;
  layout.world_size = s.world_size;
  layout.drop_last = config_.data.drop_last;
  const PassPlan plan = plan_training_epoch(s.train_indices, config_.run.seed, epoch, layout);
  const int64_t num_steps = plan.num_steps;
  std::optional<Progress> progress;
  if (is_rank0()) {
    progress.emplace(
        "epoch " + std::to_string(epoch + 1) + "/" + std::to_string(config_.run.epochs), num_steps);
  }
  const std::vector<BatchSlot>& slots = plan.slots;
  const std::vector<std::vector<int64_t>>& batches = plan.batches;
  data::BatchLoader loader(*s.train, batches, loader_options(config_, s.device));
  size_t next_batch = 0;
  const auto start = std::chrono::steady_clock::now();
  TrainSums sums;
  for (int64_t step = 0; step < num_steps; ++step) {
    if (const int signal = interrupt_signal(); signal != 0) {
      if (progress) progress->finish();
      return Error(std::string(signal == SIGINT ? "interrupted (SIGINT)" : "stopped by a signal") +
                   " in epoch " + std::to_string(epoch + 1) + ", step " + std::to_string(step + 1) +
                   " of " + std::to_string(num_steps) + "; " + last_good_checkpoint_text() +
                   (summary_.epochs_done > 0 ? "; continue with --resume" : ""));
    }
    const double step_scenes = static_cast<double>(plan.step_scenes[static_cast<size_t>(step)]);
    std::vector<int64_t> step_indices;  // this rank's scenes of the step (for error messages)
    s.optimizer->zero_grad();
    // This rank's share of the step's sums (TrainSums' flat form, float32).
    auto local_sums = torch::zeros({static_cast<int64_t>(TrainSums::kFlatSize)},
                                   torch::TensorOptions().dtype(torch::kFloat32));
    while (next_batch < slots.size() && slots[next_batch].step == step) {
      const int64_t slot = slots[next_batch].slot;
      const std::vector<int64_t>& indices = batches[next_batch];
      ++next_batch;
      const int64_t scenes_in_batch = static_cast<int64_t>(indices.size());
      step_indices.insert(step_indices.end(), indices.begin(), indices.end());
      JP_ASSIGN_OR_RETURN(auto batch, loader.next());
      if (s.device != torch::Device(torch::kCPU)) {
        batch.inputs = batch.inputs.to(s.device);
        batch.targets = batch.targets.to(s.device);
      }
      torch::manual_seed(batch_torch_seed(config_.run.seed, epoch, step, slot));
      models::ForwardOptions forward;
      forward.targets = &batch.targets;  // the CVAE's posterior; the others ignore it
      losses::LossTerms terms;
      {
        // bf16: forward and loss under autocast, backward outside it (fp32 weights and Adam).
        models::AutocastGuard autocast(s.device, s.precision);
        const auto output = s.model->forward(batch.inputs, forward);
        terms = losses::training_loss(output, batch.targets, config_.loss);
      }
      const double weight = static_cast<double>(scenes_in_batch) / step_scenes;
      (terms.loss * weight).backward();
      local_sums += TrainSums::flat_tensor(terms, weight, scenes_in_batch);
    }
    auto step_sums = local_sums.to(s.device);
    JP_RETURN_IF_ERROR(reduce_gradients(&step_sums));
    const TrainSums step_total = TrainSums::from_flat_tensor(step_sums);
    const double loss = step_total.loss.loss;
    if (!std::isfinite(loss)) {
      std::string scenes;
      for (const int64_t index : step_indices) {
        auto scene = s.train->get(index);
        scenes += (scenes.empty() ? "" : ", ") +
                  (scene ? scene->scenario_id : "#" + std::to_string(index));
      }
      const std::string where = s.world_size > 1
                                    ? " (rank " + std::to_string(s.rank) + "'s scenarios: "
                                    : " (scenarios: ";
      return Error("non-finite loss (" + std::to_string(loss) + ") at epoch " +
                   std::to_string(epoch + 1) + ", step " + std::to_string(step + 1) + where +
                   scenes + "); stopped, " + last_good_checkpoint_text());
    }
    if (config_.optim.grad_clip_norm > 0) {
      torch::nn::utils::clip_grad_norm_(s.model->parameters(), config_.optim.grad_clip_norm);
    }
    adam_step(*s.optimizer);  // Adam::step() in one pass per parameter
    sums += step_total;
    if (progress) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      char suffix[96];
      std::snprintf(suffix, sizeof(suffix), "loss %.4f, %.2f steps/s, %.1f scenes/s",
                    sums.loss.loss / static_cast<double>(step + 1),
                    elapsed > 0 ? static_cast<double>(step + 1) / elapsed : 0.0,
                    elapsed > 0 ? sums.scenes / elapsed : 0.0);
      progress->advance(1, suffix);
    }
  }
  if (progress) progress->finish();
  sums.write_means(num_steps, &record);
  record.train_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return record;
}

Status Trainer::validate(EpochRecord* record) {
  auto& s = *state_;
  if (!s.val || s.val_indices.empty()) return {};
  s.model->prepare_inference();  // eval mode; the next epoch's train() drops the packs
  torch::NoGradGuard no_grad;
  const auto settings = config_.loss;
  const PassPlan plan =
      plan_validation(s.val_indices, config_.run.val_batch_size, s.rank, s.world_size);
  const std::vector<BatchSlot>& slots = plan.slots;
  const std::vector<std::vector<int64_t>>& batches = plan.batches;
  data::BatchLoader loader(*s.val, batches, loader_options(config_, s.device));
  ValidationSums sums;
  for (size_t k = 0; k < slots.size(); ++k) {
    JP_ASSIGN_OR_RETURN(auto batch, loader.next());
    if (s.device != torch::Device(torch::kCPU)) {
      batch.inputs = batch.inputs.to(s.device);
      batch.targets = batch.targets.to(s.device);
    }
    // The CVAE's prior samples depend on the batch only, not on the rank that draws them.
    torch::manual_seed(batch_torch_seed(config_.run.seed, record->epoch, slots[k].step, -1));
    // Loss as in training (the CVAE's on its posterior); metrics on the predicted worlds (the
    // CVAE's K prior samples), ranked like the worlds the model predicts.
    models::ForwardOptions with_targets;
    with_targets.targets = &batch.targets;
    const auto output = s.model->forward(batch.inputs, with_targets);
    const auto terms = losses::training_loss(output, batch.targets, settings);
    const auto predicted = s.model->generative() ? s.model->forward(batch.inputs) : output;
    const auto metrics = evaluate_simpl(
        config_.joint() ? models::with_scene_probs_per_actor(predicted) : predicted, batch.targets);
    sums += ValidationSums::of_batch(LossSums::of(terms), static_cast<int64_t>(batches[k].size()),
                                     metrics);
  }
  if (s.comm) {  // one all-reduce of the flat sums
    const auto flat = sums.to_flat();
    JP_ASSIGN_OR_RETURN(
        const std::vector<double> total,
        s.comm->all_reduce_sum(std::vector<double>(flat.begin(), flat.end()), "validation reduce"));
    sums = ValidationSums::from_flat(total);
  }
  sums.write_means(record);
  return {};
}

Status Trainer::save(const std::filesystem::path& path, int64_t epochs_done) {
  auto& s = *state_;
  serialize::TrainingCheckpoint checkpoint;
  checkpoint.epoch = epochs_done;
  checkpoint.config_text = s.config_text;
  // Host copies (the model and optimizer stay where they are).
  checkpoint.model = serialize::module_state_dict(*s.model);
  for (auto& [name, tensor] : checkpoint.model) tensor = tensor.detach().to(torch::kCPU);
  checkpoint.optimizer = export_adam_state(*s.optimizer);
  for (auto& [index, state] : checkpoint.optimizer.state) {
    for (torch::Tensor* t : {&state.exp_avg, &state.exp_avg_sq, &state.max_exp_avg_sq}) {
      if (t->defined()) *t = t->to(torch::kCPU);
    }
  }
  checkpoint.lr_schedule.name = to_string(s.schedule->kind());
  checkpoint.lr_schedule.last_epoch = epochs_done - 1;
  checkpoint.lr_schedule.last_lr = {s.schedule->lr(std::max<int64_t>(epochs_done - 1, 0))};
  return serialize::save_checkpoint(path, checkpoint);
}

std::string Trainer::last_good_checkpoint_text() const {
  return folder_.last_good_checkpoint_text(summary_.epochs_done);
}

Expected<TrainSummary> Trainer::run(int64_t stop_epoch) {
  auto& s = *state_;
  const int64_t end =
      stop_epoch < 0 ? config_.run.epochs : std::min(stop_epoch, config_.run.epochs);
  for (int64_t epoch = summary_.epochs_done; epoch < end; ++epoch) {
    JP_ASSIGN_OR_RETURN(auto record, train_epoch(epoch));
    const bool last_epoch = epoch + 1 == config_.run.epochs;
    if ((epoch + 1) % config_.run.val_every == 0 || last_epoch) {
      JP_RETURN_IF_ERROR(validate(&record));
    }
    if (record.validated && (!s.best_value || record.val.brier_fde_k < *s.best_value)) {
      s.best_value = record.val.brier_fde_k;
      record.best = true;
    }
    summary_.history.push_back(record);
    summary_.epochs_done = epoch + 1;
    // Metrics first, then the checkpoint: a crash in between leaves one extra metrics row,
    // which a resume drops (it keeps the rows before the checkpoint's epoch).
    // Rank 0 writes; the others wait for it, so a failed write stops every rank.
    Status saved;
    if (is_rank0()) {
      saved = folder_.write_metrics(summary_.history);
      if (saved && record.best) saved = save(folder_.best_checkpoint(), epoch + 1);
      if (saved) saved = save(folder_.last_checkpoint(), epoch + 1);
    }
    JP_RETURN_IF_ERROR(s.comm ? s.comm->agree(saved, "checkpoint") : saved);
    if (!is_rank0()) continue;  // rank 0 logs
    const double scenes_per_s =
        record.train_seconds > 0 ? static_cast<double>(record.train_scenes) / record.train_seconds
                                 : 0.0;
    if (record.validated) {
      log::info(
          "epoch {}: lr {:.2e} train loss {:.4f} ({:.1f} scenes/s) | val loss {:.4f} "
          "minFDE6 {:.3f} brier-minFDE6 {:.3f} MR6 {:.3f}{}",
          epoch + 1, record.lr, record.train_loss, scenes_per_s, record.val_loss,
          record.val.minfde_k, record.val.brier_fde_k, record.val.mr_k,
          record.best ? " (best)" : "");
    } else {
      log::info("epoch {}: lr {:.2e} train loss {:.4f} ({:.1f} scenes/s)", epoch + 1, record.lr,
                record.train_loss, scenes_per_s);
    }
  }
  for (const auto& r : summary_.history) {
    if (r.best) summary_.best_epoch = r.epoch;
  }
  return summary_;
}

Status check_warm_start(const TrainConfig& config) {
  JP_ASSIGN_OR_RETURN(const serialize::StateDict weights,
                      serialize::read_model_weights(config.init.checkpoint));
  std::shared_ptr<models::MotionModelImpl> model;
  try {
    model = models::make_model(config.model);
  } catch (const ContractError& e) {
    return Error(std::string("model: ") + e.what());
  }
  auto report =
      apply_warm_start(*model, weights, config.init.partial, "--init " + config.init.checkpoint);
  if (!report) {
    return Error(report.error() +
                 (config.init.partial ? "" : " (another architecture: add --init-partial)"));
  }
  if (config.init.partial) std::printf("--init-partial: %s\n", report->summary().c_str());
  return {};
}

Expected<std::vector<EpochRecord>> read_metrics(const std::filesystem::path& run_dir) {
  return RunFolder(run_dir).read_metrics();
}

}  // namespace jp::train
