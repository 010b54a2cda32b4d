#include "jp/train/trainer.h"

#include <torch/torch.h>

#include <csignal>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "jp/core/file_util.h"
#include "jp/core/hash.h"
#include "jp/core/log.h"
#include "jp/core/progress.h"
#include "jp/core/check.h"
#include "jp/core/dir_lock.h"
#include "jp/core/interrupt.h"
#include "jp/data/batch_loader.h"
#include "jp/losses/training_loss.h"
#include "jp/train/adam_step.h"
#include "jp/models/device.h"
#include "jp/models/model_factory.h"
#include "jp/models/precision.h"
#include "jp/models/threads.h"
#include "jp/serialize/checkpoint.h"
#include "jp/serialize/file_digest.h"
#include "jp/train/lr_schedule.h"
#include "jp/train/optimizer_state.h"
#include "jp/train/warm_start.h"

namespace jp::train {

namespace {

uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// torch's generator seed for the dropout masks (and CVAE noise) of one batch: training slot
// `slot` of step `step`, or validation batch `step` with slot -1.
uint64_t batch_torch_seed(uint64_t seed, int64_t epoch, int64_t step, int64_t slot) {
  uint64_t state = seed ^ (0xD1B54A32D192ED03ull * static_cast<uint64_t>(epoch + 1));
  state = splitmix64(state) ^ (0x9E3779B97F4A7C15ull * static_cast<uint64_t>(step + 1));
  state = splitmix64(state) ^ (0xBF58476D1CE4E5B9ull * static_cast<uint64_t>(slot + 2));
  return splitmix64(state) >> 1;
}

nlohmann::ordered_json to_json(const EpochRecord& r) {
  nlohmann::ordered_json j;
  j["epoch"] = r.epoch + 1;  // files count epochs from 1, like the logs (docs/evaluation.md)
  j["lr"] = r.lr;
  j["train_loss"] = r.train_loss;
  j["train_cls"] = r.train_cls;
  j["train_reg"] = r.train_reg;
  j["train_yaw"] = r.train_yaw;
  j["train_kl"] = r.train_kl;
  j["train_scenes"] = r.train_scenes;
  j["train_seconds"] = r.train_seconds;
  j["validated"] = r.validated;
  if (r.validated) {
    j["val_loss"] = r.val_loss;
    j["val_cls"] = r.val_cls;
    j["val_reg"] = r.val_reg;
    j["val_yaw"] = r.val_yaw;
    j["val_kl"] = r.val_kl;
    j["val_scenes"] = r.val.num_scenes;
    j["val_minade_1"] = r.val.minade_1;
    j["val_minfde_1"] = r.val.minfde_1;
    j["val_mr_1"] = r.val.mr_1;
    j["val_brier_fde_1"] = r.val.brier_fde_1;
    j["val_minade_k"] = r.val.minade_k;
    j["val_minfde_k"] = r.val.minfde_k;
    j["val_mr_k"] = r.val.mr_k;
    j["val_brier_fde_k"] = r.val.brier_fde_k;
  }
  j["best"] = r.best;
  return j;
}

Expected<EpochRecord> from_json(const nlohmann::json& j) {
  try {
    EpochRecord r;
    r.epoch = j.at("epoch").get<int64_t>() - 1;  // 1-based in the file
    if (r.epoch < 0) return Error("epoch must be >= 1");
    r.lr = j.at("lr").get<double>();
    r.train_loss = j.at("train_loss").get<double>();
    r.train_cls = j.at("train_cls").get<double>();
    r.train_reg = j.at("train_reg").get<double>();
    r.train_yaw = j.at("train_yaw").get<double>();
    r.train_kl = j.value("train_kl", 0.0);  // absent in runs before the ELBO existed
    r.train_scenes = j.at("train_scenes").get<int64_t>();
    r.train_seconds = j.at("train_seconds").get<double>();
    r.validated = j.at("validated").get<bool>();
    if (r.validated) {
      r.val_loss = j.at("val_loss").get<double>();
      r.val_cls = j.at("val_cls").get<double>();
      r.val_reg = j.at("val_reg").get<double>();
      r.val_yaw = j.at("val_yaw").get<double>();
      r.val_kl = j.value("val_kl", 0.0);
      r.val.num_scenes = j.at("val_scenes").get<int64_t>();
      r.val.minade_1 = j.at("val_minade_1").get<double>();
      r.val.minfde_1 = j.at("val_minfde_1").get<double>();
      r.val.mr_1 = j.at("val_mr_1").get<double>();
      r.val.brier_fde_1 = j.at("val_brier_fde_1").get<double>();
      r.val.minade_k = j.at("val_minade_k").get<double>();
      r.val.minfde_k = j.at("val_minfde_k").get<double>();
      r.val.mr_k = j.at("val_mr_k").get<double>();
      r.val.brier_fde_k = j.at("val_brier_fde_k").get<double>();
    }
    r.best = j.at("best").get<bool>();
    return r;
  } catch (const nlohmann::json::exception& e) {
    return Error(std::string("bad metrics record: ") + e.what());
  }
}

std::vector<int64_t> first_n(int64_t size, int64_t limit) {
  const int64_t n = limit > 0 ? std::min(size, limit) : size;
  std::vector<int64_t> out(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) out[static_cast<size_t>(i)] = i;
  return out;
}

// The loader of a training or validation pass: run.workers threads; pinned batches for a GPU.
data::LoaderOptions loader_options(const TrainConfig& config, const torch::Device& device) {
  data::LoaderOptions options;
  options.workers = config.run.workers;
  options.collate.pin_memory = device.is_cuda();
  return options;
}

// The indices whose scene has at least one future step (test-split scenes have none and teach
// nothing); logs how many were left out. Reads record headers only (a corrupt record is found
// when its batch is loaded).
Expected<std::vector<int64_t>> with_future(const data::SceneDataset& dataset,
                                           const std::vector<int64_t>& indices, const char* what) {
  std::vector<int64_t> out;
  for (const int64_t i : indices) {
    if (dataset.has_future_steps(i)) out.push_back(i);
  }
  if (out.size() < indices.size()) {
    log::warn("{} data: {} of {} scenes have no future steps and are left out", what,
              indices.size() - out.size(), indices.size());
  }
  return out;
}

// A resume continues the run of the folder: the checkpoint's configuration must equal the run
// folder's config.yaml and the requested one in every key that defines the run
// (resumable_key() lists those a resume may change).
Status check_resume_identity(const TrainConfig& requested, const std::string& checkpoint_text,
                             const std::filesystem::path& run_dir) {
  const auto last = run_dir / kLastCheckpointName;
  auto stored = load_train_config_text(checkpoint_text, last.string(), {});
  if (!stored) return Error("--resume: " + stored.error());
  const auto folder_config = run_dir / kConfigName;
  std::error_code ec;
  if (std::filesystem::exists(folder_config, ec)) {
    auto folder = load_train_config(folder_config.string(), {});
    if (!folder) return Error("--resume: " + folder.error());
    if (const std::string diff = first_identity_difference(*stored, *folder); !diff.empty()) {
      return Error("--resume: " + last.string() + " is not the checkpoint of the run in " +
                   run_dir.string() + " (" + diff + " in the checkpoint vs " +
                   kConfigName + "); refusing to mix two models in one run folder");
    }
  }
  if (const std::string diff = first_identity_difference(*stored, requested); !diff.empty()) {
    return Error("--resume: the run's configuration cannot change on resume (" + diff +
                 " in the checkpoint vs requested); only run.epochs, run.threads, run.device, "
                 "run.val_every, run.val_batch_size and model.fusion_path may");
  }
  return {};
}

}  // namespace

std::vector<int64_t> epoch_permutation(int64_t n, uint64_t seed, int64_t epoch) {
  std::vector<int64_t> order(static_cast<size_t>(std::max<int64_t>(n, 0)));
  for (int64_t i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
  uint64_t state = seed * 0x2545F4914F6CDD1Dull + static_cast<uint64_t>(epoch) + 1;
  for (int64_t i = n - 1; i > 0; --i) {
    // Unbiased index in [0, i] by rejection.
    const uint64_t bound = static_cast<uint64_t>(i) + 1;
    const uint64_t limit = UINT64_MAX - UINT64_MAX % bound;
    uint64_t r = splitmix64(state);
    while (r >= limit) r = splitmix64(state);
    std::swap(order[static_cast<size_t>(i)], order[static_cast<size_t>(r % bound)]);
  }
  return order;
}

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
  DirLock run_lock;  // rank 0: the run folder has one writer
};

Trainer::~Trainer() = default;

models::MotionModelImpl& Trainer::model() { return *state_->model; }

bool Trainer::is_rank0() const { return state_->rank == 0; }

Expected<std::unique_ptr<Trainer>> Trainer::create(TrainConfig config, Data data,
                                                   std::filesystem::path run_dir, bool resume,
                                                   std::shared_ptr<Communicator> comm) {
  auto trainer = create_local(std::move(config), std::move(data), std::move(run_dir), resume, comm);
  if (!comm) return trainer;
  // One rank's failure (a bad run folder on rank 0, unreadable data on another) stops them all.
  JP_RETURN_IF_ERROR(comm->agree(trainer.status(), "start-up"));
  auto& s = *(*trainer)->state_;
  // Same configuration and data everywhere, then rank 0's parameters and buffers everywhere
  // (they are equal already when the seeds are; the broadcast makes it so whatever happened).
  const std::string fingerprint = s.config_text + "\ntrain scenes " +
                                  std::to_string(s.train_indices.size()) + "\nval scenes " +
                                  std::to_string(s.val_indices.size());
  JP_ASSIGN_OR_RETURN(const bool same, comm->all_equal(fnv1a(fingerprint), "configuration check"));
  if (!same) {
    return Error("rank " + std::to_string(s.rank) + ": the ranks differ in configuration or data "
                 "(give every rank the same flags, --data and run folder)");
  }
  std::vector<torch::Tensor> state_tensors;
  for (const auto& p : s.model->parameters()) state_tensors.push_back(p.data());
  for (const auto& b : s.model->buffers()) state_tensors.push_back(b);
  JP_RETURN_IF_ERROR(comm->broadcast(state_tensors, "parameter broadcast"));
  if (s.rank == 0) {
    log::info("data parallel: {} ranks ({}), global batch {} = {} ranks x {} x batch {}",
              s.world_size, comm->backend(),
              s.world_size * (*trainer)->config_.run.accumulate * (*trainer)->config_.run.batch_size,
              s.world_size, (*trainer)->config_.run.accumulate, (*trainer)->config_.run.batch_size);
  }
  return trainer;
}

Expected<std::unique_ptr<Trainer>> Trainer::create_local(TrainConfig config, Data data,
                                                         std::filesystem::path run_dir, bool resume,
                                                         std::shared_ptr<Communicator> comm) {
  JP_RETURN_IF_ERROR(config.validate());
  if (!resume && !config.init.checkpoint.empty() && config.init.sha256.empty()) {
    // The warm-start file's digest goes into config.yaml and every checkpoint (the CLI has
    // computed it already; a library caller may leave it to the trainer).
    JP_ASSIGN_OR_RETURN(config.init.sha256, serialize::sha256_file_hex(config.init.checkpoint));
  }
  std::unique_ptr<Trainer> trainer(new Trainer());
  trainer->config_ = config;
  trainer->run_dir_ = run_dir;
  trainer->state_ = std::make_unique<State>();
  auto& s = *trainer->state_;
  s.comm = comm;
  if (comm) {
    s.rank = comm->rank();
    s.world_size = comm->world_size();
  }
  {
    auto device = models::parse_device(config.run.device);
    if (!device) return Error("run.device: " + device.error());
    s.device = *device;
  }
  s.precision = config.run.precision;  // validated with the configuration
  if (comm && s.device.is_cuda() && !s.device.has_index()) {
    s.device = torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(comm->env().local_rank));
  }
  // run.threads 0: this machine's cores, shared by the ranks on it.
  const int local_ranks = comm ? comm->env().local_world_size : 1;
  const int threads =
      config.run.threads > 0
          ? config.run.threads
          : std::max(1, static_cast<int>(std::max(1u, std::thread::hardware_concurrency())) /
                            local_ranks);
  models::set_num_threads(threads);

  data::SceneDatasetOptions train_options;
  train_options.augment = config.data.augment;
  train_options.flip.probability = config.data.flip_probability;
  train_options.seed = config.run.seed;
  auto train = data::SceneDataset::open(data.train_cache, train_options);
  if (!train) return Error("training data: " + train.error());
  s.train.emplace(std::move(*train));
  JP_ASSIGN_OR_RETURN(s.train_indices,
                      with_future(*s.train, first_n(s.train->size(), config.data.max_train_scenes),
                                  "training"));
  if (s.train_indices.empty()) {
    return Error("training data " + data.train_cache.string() + ": no scenes with a future");
  }
  if (!data.val_cache.empty()) {
    auto val = data::SceneDataset::open(data.val_cache, {});
    if (!val) return Error("validation data: " + val.error());
    s.val.emplace(std::move(*val));
    JP_ASSIGN_OR_RETURN(s.val_indices,
                        with_future(*s.val, first_n(s.val->size(), config.data.max_val_scenes),
                                    "validation"));
  }

  std::error_code ec;
  const auto last = run_dir / kLastCheckpointName;
  if (s.rank == 0) {  // the other ranks never write the run folder
    if (!resume && std::filesystem::exists(last, ec)) {
      return Error(run_dir.string() + ": holds a run already (" + kLastCheckpointName +
                   "); use --resume to continue it or another --out");
    }
    // One writer per run folder (shared with a caller of this process that locked it already).
    JP_ASSIGN_OR_RETURN(s.run_lock, DirLock::acquire(run_dir, "run folder"));
  }

  torch::manual_seed(config.run.seed);  // initialisation
  try {
    s.model = models::make_model(config.model);
  } catch (const ContractError& e) {
    return Error(std::string("model: ") + e.what());
  }
  if (!resume && !config.init.checkpoint.empty()) {
    // Warm start: the file's weights, then a fresh optimizer and schedule below.
    JP_ASSIGN_OR_RETURN(const serialize::StateDict weights,
                        serialize::read_model_weights(config.init.checkpoint));
    JP_ASSIGN_OR_RETURN(const WarmStartReport report,
                        apply_warm_start(*s.model, weights, config.init.partial,
                                         config.init.checkpoint));
    if (s.rank == 0) {
      log::info("warm start from {}{}: {}", config.init.checkpoint,
                config.init.partial ? " (partial)" : "", report.summary());
    }
  }
  s.model->to(s.device);
  torch::optim::AdamOptions adam(config.optim.lr);
  adam.betas({config.optim.beta1, config.optim.beta2})
      .eps(config.optim.eps)
      .weight_decay(config.optim.weight_decay);
  s.optimizer = std::make_unique<torch::optim::Adam>(s.model->parameters(), adam);
  s.schedule = std::make_unique<LrSchedule>(config.optim);
  s.config_text = dump_train_config(config);

  if (resume) {
    if (!std::filesystem::exists(last, ec)) {
      return Error(run_dir.string() + ": nothing to resume (no " + kLastCheckpointName + ")" +
                   (s.rank > 0 ? " on rank " + std::to_string(s.rank) +
                                     "; every rank reads the run folder to resume" : ""));
    }
    JP_ASSIGN_OR_RETURN(auto checkpoint, serialize::load_checkpoint(last));
    JP_RETURN_IF_ERROR(check_resume_identity(config, checkpoint.config_text, run_dir));
    JP_RETURN_IF_ERROR(serialize::load_state_dict(*s.model, checkpoint.model, last.string()));
    JP_RETURN_IF_ERROR(import_adam_state(checkpoint.optimizer, *s.optimizer, last.string()));
    s.model->to(s.device);
    if (s.device != torch::Device(torch::kCPU)) {  // the restored moments live on the host
      for (auto& [key, base] : s.optimizer->state()) {
        auto& adam_state = static_cast<torch::optim::AdamParamState&>(*base);
        adam_state.exp_avg(adam_state.exp_avg().to(s.device));
        adam_state.exp_avg_sq(adam_state.exp_avg_sq().to(s.device));
        if (adam_state.max_exp_avg_sq().defined()) {
          adam_state.max_exp_avg_sq(adam_state.max_exp_avg_sq().to(s.device));
        }
      }
    }
    s.start_epoch = checkpoint.epoch;
    auto history = read_metrics(run_dir);
    if (!history) return Error("resume: " + history.error());
    for (auto& record : *history) {
      if (record.epoch >= s.start_epoch) break;
      if (record.validated && (!s.best_value || record.val.brier_fde_k < *s.best_value)) {
        s.best_value = record.val.brier_fde_k;
      }
      trainer->summary_.history.push_back(record);
    }
    if (static_cast<int64_t>(trainer->summary_.history.size()) != s.start_epoch) {
      return Error(run_dir.string() + ": " + kMetricsJsonlName + " has " +
                   std::to_string(trainer->summary_.history.size()) +
                   " epochs but the checkpoint " + std::to_string(s.start_epoch));
    }
    log::info("resuming {} after epoch {}", run_dir.string(), s.start_epoch);
  }
  trainer->summary_.first_epoch = s.start_epoch;
  trainer->summary_.epochs_done = s.start_epoch;
  if (s.rank == 0) JP_RETURN_IF_ERROR(write_file_atomic(run_dir / kConfigName, s.config_text));
  return trainer;
}

Status Trainer::reduce_gradients(torch::Tensor* loss_terms) {
  auto& s = *state_;
  if (!s.comm) return {};
  // Every parameter takes part in a fixed order (one without a gradient adds zeros). The step's
  // loss terms and a has-gradient flag per parameter ride along in the last bucket; a parameter
  // that got no gradient on any rank gets none after the sum either, so Adam skips it exactly as
  // a single process would (DDP's unused parameters).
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
  auto flags = torch::tensor(used).to(loss_terms->device());
  tensors.push_back(*loss_terms);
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

  const auto order = epoch_permutation(static_cast<int64_t>(s.train_indices.size()),
                                       config_.run.seed, epoch);
  const int64_t bs = config_.run.batch_size;
  const int64_t accumulate = config_.run.accumulate;
  const int64_t step_size = bs * accumulate * s.world_size;  // scenes per optimizer step
  const int64_t n = static_cast<int64_t>(order.size());
  int64_t num_steps = config_.data.drop_last ? n / step_size : (n + step_size - 1) / step_size;
  if (num_steps == 0) num_steps = 1;  // fewer scenes than a step: one short step
  std::optional<Progress> progress;
  if (is_rank0()) {
    progress.emplace("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(config_.run.epochs),
                     num_steps);
  }
  // This rank's batches of the epoch, in the order the loop takes them: (step, slot) for every
  // non-empty slot (a short last step leaves some empty).
  std::vector<std::vector<int64_t>> rank_batches;
  std::vector<std::pair<int64_t, int64_t>> batch_slots;  // per batch: (step, accumulation slot m)
  for (int64_t step = 0; step < num_steps; ++step) {
    const int64_t step_begin = step * step_size;
    const int64_t step_end = std::min(n, step_begin + step_size);
    for (int64_t m = 0; m < accumulate; ++m) {
      const int64_t begin = step_begin + (s.rank * accumulate + m) * bs;
      const int64_t end = std::min(step_end, begin + bs);
      if (begin >= end) continue;
      std::vector<int64_t> indices;
      for (int64_t i = begin; i < end; ++i) {
        indices.push_back(s.train_indices[static_cast<size_t>(order[static_cast<size_t>(i)])]);
      }
      rank_batches.push_back(std::move(indices));
      batch_slots.push_back({step, m});
    }
  }
  data::BatchLoader loader(*s.train, rank_batches, loader_options(config_, s.device));
  size_t next_batch = 0;
  const auto start = std::chrono::steady_clock::now();
  double sums[5] = {0, 0, 0, 0, 0};
  for (int64_t step = 0; step < num_steps; ++step) {
    if (const int signal = interrupt_signal(); signal != 0) {
      if (progress) progress->finish();
      return Error(std::string(signal == SIGINT ? "interrupted (SIGINT)" : "stopped by a signal") +
                   " in epoch " + std::to_string(epoch + 1) + ", step " + std::to_string(step + 1) +
                   " of " + std::to_string(num_steps) + "; " + last_good_checkpoint_text() +
                   (summary_.epochs_done > 0 ? "; continue with --resume" : ""));
    }
    const int64_t step_begin = step * step_size;
    const int64_t step_end = std::min(n, step_begin + step_size);
    const double step_scenes = static_cast<double>(step_end - step_begin);
    std::vector<int64_t> step_indices;  // this rank's scenes of the step (for error messages)
    s.optimizer->zero_grad();
    // This rank's share of the step's loss terms (loss, cls, reg, yaw, kl), weighted by scenes.
    auto local_terms = torch::zeros({5}, torch::TensorOptions().dtype(torch::kFloat32));
    while (next_batch < batch_slots.size() && batch_slots[next_batch].first == step) {
      const int64_t m = batch_slots[next_batch].second;
      const int64_t slot = s.rank * accumulate + m;
      const std::vector<int64_t>& indices = rank_batches[next_batch];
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
      local_terms += torch::stack({terms.loss.detach(), terms.cls_loss.detach(),
                                   terms.reg_loss.detach(), terms.yaw_loss.detach(),
                                   terms.kl_loss.detach()})
                         .to(torch::kCPU, torch::kFloat32) *
                     weight;
    }
    auto step_terms = local_terms.to(s.device);
    JP_RETURN_IF_ERROR(reduce_gradients(&step_terms));
    const auto host_terms = step_terms.to(torch::kCPU);
    const float* terms = host_terms.data_ptr<float>();
    const double loss = terms[0];
    if (!std::isfinite(loss)) {
      std::string scenes;
      for (const int64_t index : step_indices) {
        auto scene = s.train->get(index);
        scenes += (scenes.empty() ? "" : ", ") + (scene ? scene->scenario_id : "#" + std::to_string(index));
      }
      const std::string where =
          s.world_size > 1 ? " (rank " + std::to_string(s.rank) + "'s scenarios: "
                           : " (scenarios: ";
      return Error("non-finite loss (" + std::to_string(loss) + ") at epoch " +
                   std::to_string(epoch + 1) + ", step " + std::to_string(step + 1) + where +
                   scenes + "); stopped, " + last_good_checkpoint_text());
    }
    if (config_.optim.grad_clip_norm > 0) {
      torch::nn::utils::clip_grad_norm_(s.model->parameters(), config_.optim.grad_clip_norm);
    }
    adam_step(*s.optimizer);  // Adam::step() in one pass per parameter
    for (int i = 0; i < 5; ++i) sums[i] += terms[i];
    record.train_scenes += step_end - step_begin;
    if (progress) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      char suffix[96];
      std::snprintf(suffix, sizeof(suffix), "loss %.4f, %.2f steps/s, %.1f scenes/s",
                    sums[0] / static_cast<double>(step + 1),
                    elapsed > 0 ? static_cast<double>(step + 1) / elapsed : 0.0,
                    elapsed > 0 ? static_cast<double>(record.train_scenes) / elapsed : 0.0);
      progress->advance(1, suffix);
    }
  }
  if (progress) progress->finish();
  const double nb = static_cast<double>(num_steps);
  record.train_loss = sums[0] / nb;
  record.train_cls = sums[1] / nb;
  record.train_reg = sums[2] / nb;
  record.train_yaw = sums[3] / nb;
  record.train_kl = sums[4] / nb;
  record.train_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return record;
}

Status Trainer::validate(EpochRecord* record) {
  auto& s = *state_;
  if (!s.val || s.val_indices.empty()) return {};
  s.model->eval();
  torch::NoGradGuard no_grad;
  const int64_t bs = config_.run.val_batch_size;
  const int64_t n = static_cast<int64_t>(s.val_indices.size());
  const int64_t num_batches = (n + bs - 1) / bs;
  // Scene-weighted sums: 5 loss terms, the scene count, the 8 metrics and their scene count.
  std::vector<double> sums(15, 0.0);
  const auto settings = config_.loss;
  std::vector<std::vector<int64_t>> rank_batches;
  for (int64_t batch_idx = s.rank; batch_idx < num_batches; batch_idx += s.world_size) {
    const int64_t begin = batch_idx * bs;
    rank_batches.emplace_back(s.val_indices.begin() + begin,
                              s.val_indices.begin() + std::min(n, begin + bs));
  }
  data::BatchLoader loader(*s.val, rank_batches, loader_options(config_, s.device));
  for (int64_t batch_idx = s.rank, k = 0; batch_idx < num_batches;
       batch_idx += s.world_size, ++k) {
    const std::vector<int64_t>& indices = rank_batches[static_cast<size_t>(k)];
    JP_ASSIGN_OR_RETURN(auto batch, loader.next());
    if (s.device != torch::Device(torch::kCPU)) {
      batch.inputs = batch.inputs.to(s.device);
      batch.targets = batch.targets.to(s.device);
    }
    // The CVAE's prior samples depend on the batch only, not on the rank that draws them.
    torch::manual_seed(batch_torch_seed(config_.run.seed, record->epoch, batch_idx, -1));
    // Loss as in training (the CVAE's on its posterior); metrics on the predicted worlds (the
    // CVAE's K prior samples), ranked like the worlds the model predicts.
    models::ForwardOptions with_targets;
    with_targets.targets = &batch.targets;
    const auto output = s.model->forward(batch.inputs, with_targets);
    const auto terms = losses::training_loss(output, batch.targets, settings);
    const auto predicted = s.model->generative() ? s.model->forward(batch.inputs) : output;
    const double w = static_cast<double>(indices.size());
    sums[0] += terms.loss.item<double>() * w;
    sums[1] += terms.cls_loss.item<double>() * w;
    sums[2] += terms.reg_loss.item<double>() * w;
    sums[3] += terms.yaw_loss.item<double>() * w;
    sums[4] += terms.kl_loss.item<double>() * w;
    sums[5] += w;
    const auto m = evaluate_simpl(
        config_.joint() ? models::with_scene_probs_per_actor(predicted) : predicted,
        batch.targets);
    const double mw = static_cast<double>(m.num_scenes);
    const double values[8] = {m.minade_1, m.minfde_1, m.mr_1, m.brier_fde_1,
                              m.minade_k, m.minfde_k, m.mr_k, m.brier_fde_k};
    for (int i = 0; i < 8; ++i) sums[static_cast<size_t>(6 + i)] += values[i] * mw;
    sums[14] += mw;
  }
  if (s.comm) {
    JP_ASSIGN_OR_RETURN(sums, s.comm->all_reduce_sum(sums, "validation reduce"));
  }
  const double scenes = sums[5];
  record->validated = true;
  record->val_loss = sums[0] / scenes;
  record->val_cls = sums[1] / scenes;
  record->val_reg = sums[2] / scenes;
  record->val_yaw = sums[3] / scenes;
  record->val_kl = sums[4] / scenes;
  SimplEvalMetrics metrics;
  metrics.num_scenes = static_cast<int64_t>(std::llround(sums[14]));
  if (metrics.num_scenes > 0) {
    double* fields[8] = {&metrics.minade_1, &metrics.minfde_1, &metrics.mr_1,
                         &metrics.brier_fde_1, &metrics.minade_k, &metrics.minfde_k,
                         &metrics.mr_k, &metrics.brier_fde_k};
    for (int i = 0; i < 8; ++i) *fields[i] = sums[static_cast<size_t>(6 + i)] / sums[14];
  }
  record->val = metrics;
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
  if (summary_.epochs_done == 0) {
    return "no checkpoint was written yet (the run stopped in its first epoch)";
  }
  return "the last good checkpoint is " + (run_dir_ / kLastCheckpointName).string() +
         " (after epoch " + std::to_string(summary_.epochs_done) + ")";
}

Status Trainer::write_metrics() const {
  std::string jsonl, csv;
  csv = "epoch,lr,train_loss,train_cls,train_reg,train_yaw,train_kl,train_scenes,train_seconds,"
        "val_loss,val_cls,val_reg,val_yaw,val_kl,val_scenes,val_minade_1,val_minfde_1,val_mr_1,val_brier_fde_1,"
        "val_minade_k,val_minfde_k,val_mr_k,val_brier_fde_k,best\n";
  for (const auto& r : summary_.history) {
    jsonl += to_json(r).dump() + "\n";
    char line[1024];
    if (r.validated) {
      std::snprintf(line, sizeof(line),
                    "%ld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%ld,%.3f,%.9g,%.9g,%.9g,%.9g,%.9g,%ld,%.9g,"
                    "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d\n",
                    static_cast<long>(r.epoch + 1), r.lr, r.train_loss, r.train_cls, r.train_reg,
                    r.train_yaw, r.train_kl, static_cast<long>(r.train_scenes), r.train_seconds,
                    r.val_loss, r.val_cls, r.val_reg, r.val_yaw, r.val_kl,
                    static_cast<long>(r.val.num_scenes),
                    r.val.minade_1, r.val.minfde_1, r.val.mr_1, r.val.brier_fde_1, r.val.minade_k,
                    r.val.minfde_k, r.val.mr_k, r.val.brier_fde_k, r.best ? 1 : 0);
    } else {
      std::snprintf(line, sizeof(line),
                    "%ld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%ld,%.3f,,,,,,,,,,,,,,,%d\n",
                    static_cast<long>(r.epoch + 1), r.lr, r.train_loss, r.train_cls, r.train_reg,
                    r.train_yaw, r.train_kl, static_cast<long>(r.train_scenes), r.train_seconds,
                    r.best ? 1 : 0);
    }
    csv += line;
  }
  JP_RETURN_IF_ERROR(write_file_atomic(run_dir_ / kMetricsJsonlName, jsonl));
  return write_file_atomic(run_dir_ / kMetricsCsvName, csv);
}

Expected<TrainSummary> Trainer::run(int64_t stop_epoch) {
  auto& s = *state_;
  const int64_t end = stop_epoch < 0 ? config_.run.epochs : std::min(stop_epoch, config_.run.epochs);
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
      saved = write_metrics();
      if (saved && record.best) saved = save(run_dir_ / kBestCheckpointName, epoch + 1);
      if (saved) saved = save(run_dir_ / kLastCheckpointName, epoch + 1);
    }
    JP_RETURN_IF_ERROR(s.comm ? s.comm->agree(saved, "checkpoint") : saved);
    if (!is_rank0()) continue;  // rank 0 logs
    const double scenes_per_s = record.train_seconds > 0
                                    ? static_cast<double>(record.train_scenes) / record.train_seconds
                                    : 0.0;
    if (record.validated) {
      log::info("epoch {}: lr {:.2e} train loss {:.4f} ({:.1f} scenes/s) | val loss {:.4f} "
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
  auto report = apply_warm_start(*model, weights, config.init.partial,
                                 "--init " + config.init.checkpoint);
  if (!report) {
    return Error(report.error() +
                 (config.init.partial ? "" : " (another architecture: add --init-partial)"));
  }
  if (config.init.partial) std::printf("--init-partial: %s\n", report->summary().c_str());
  return {};
}

Expected<std::vector<EpochRecord>> read_metrics(const std::filesystem::path& run_dir) {
  const auto path = run_dir / kMetricsJsonlName;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::vector<EpochRecord>{};
  JP_ASSIGN_OR_RETURN(const std::string text, read_file_text(path, 64 << 20));
  std::vector<EpochRecord> out;
  size_t begin = 0;
  int line_no = 0;
  while (begin < text.size()) {
    size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    ++line_no;
    const std::string line = text.substr(begin, end - begin);
    begin = end + 1;
    if (line.empty()) continue;
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded()) {
      return Error(path.string() + ": line " + std::to_string(line_no) + " is not JSON");
    }
    auto record = from_json(j);
    if (!record) return Error(path.string() + ": line " + std::to_string(line_no) + ": " + record.error());
    out.push_back(*record);
  }
  return out;
}

}  // namespace jp::train
