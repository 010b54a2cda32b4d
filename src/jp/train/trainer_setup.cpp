// Trainer::create: seeding, the device and precision, threads, the data, the model (fresh or warm
// started), Adam and the LR schedule, the resume from last.ckpt, and the ranks' agreement on all
// of it. The loop is in trainer.cpp.
#include <torch/torch.h>

#include <algorithm>
#include <thread>

#include "jp/core/check.h"
#include "jp/core/hash.h"
#include "jp/core/log.h"
#include "jp/models/device.h"
#include "jp/models/model_factory.h"
#include "jp/models/threads.h"
#include "jp/serialize/checkpoint.h"
#include "jp/serialize/file_digest.h"
#include "jp/train/optimizer_state.h"
#include "jp/train/trainer.h"
#include "jp/train/trainer_state.h"
#include "jp/train/warm_start.h"

namespace jp::train {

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
    return Error("rank " + std::to_string(s.rank) +
                 ": the ranks differ in configuration or data "
                 "(give every rank the same flags, --data and run folder)");
  }
  std::vector<torch::Tensor> state_tensors;
  for (const auto& p : s.model->parameters()) state_tensors.push_back(p.data());
  for (const auto& b : s.model->buffers()) state_tensors.push_back(b);
  JP_RETURN_IF_ERROR(comm->broadcast(state_tensors, "parameter broadcast"));
  if (s.rank == 0) {
    log::info(
        "data parallel: {} ranks ({}), global batch {} = {} ranks x {} x batch {}", s.world_size,
        comm->backend(),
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
  trainer->folder_ = RunFolder(run_dir);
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
  s.train_indices = usable_scenes(*s.train, config.data.max_train_scenes, "training");
  if (s.train_indices.empty()) {
    return Error("training data " + data.train_cache.string() + ": no scenes with a future");
  }
  if (!data.val_cache.empty()) {
    auto val = data::SceneDataset::open(data.val_cache, {});
    if (!val) return Error("validation data: " + val.error());
    s.val.emplace(std::move(*val));
    s.val_indices = usable_scenes(*s.val, config.data.max_val_scenes, "validation");
  }

  RunFolder& folder = trainer->folder_;
  if (s.rank == 0) JP_RETURN_IF_ERROR(folder.open_for_writing(resume));  // the only writer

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
    JP_ASSIGN_OR_RETURN(
        const WarmStartReport report,
        apply_warm_start(*s.model, weights, config.init.partial, config.init.checkpoint));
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
    const auto last = folder.last_checkpoint();
    std::error_code ec;
    if (!std::filesystem::exists(last, ec)) {
      return Error(run_dir.string() + ": nothing to resume (no " + kLastCheckpointName + ")" +
                   (s.rank > 0 ? " on rank " + std::to_string(s.rank) +
                                     "; every rank reads the run folder to resume"
                               : ""));
    }
    JP_ASSIGN_OR_RETURN(auto checkpoint, serialize::load_checkpoint(last));
    JP_RETURN_IF_ERROR(folder.check_resume_identity(config, checkpoint.config_text));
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
    JP_ASSIGN_OR_RETURN(trainer->summary_.history, folder.history_before(s.start_epoch));
    for (const auto& record : trainer->summary_.history) {
      if (record.validated && (!s.best_value || record.val.brier_fde_k < *s.best_value)) {
        s.best_value = record.val.brier_fde_k;
      }
    }
    log::info("resuming {} after epoch {}", run_dir.string(), s.start_epoch);
  }
  trainer->summary_.first_epoch = s.start_epoch;
  trainer->summary_.epochs_done = s.start_epoch;
  if (s.rank == 0) JP_RETURN_IF_ERROR(folder.write_config(s.config_text));
  return trainer;
}

}  // namespace jp::train
