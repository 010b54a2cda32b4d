// `jointpred train --config FILE --data DIR --out RUN_DIR [--set key=value ...] [--resume]`:
// trains a model (train/trainer.h). DIR is either a cache root (`train/` and `val/` scene
// caches written by `jointpred preprocess --out`), a single cache, or an AV2 tree with `train/`
// and `val/` splits, which is preprocessed once into RUN_DIR/cache/<split>. Validation data is
// the val/ split, or --val-data DIR; training without any is the explicit choice --no-val.
// The run folder is locked (core/dir_lock.h): a second writer of it is refused.
// With --resume the configuration is the one stored in RUN_DIR/last.ckpt, plus --set overrides
// (e.g. run.epochs to train further).
//
// Under torchrun's variables (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT, LOCAL_RANK; set by
// `jointpred launch` or torchrun) the process is one rank of a data-parallel run
// (train/communicator.h): rank 0 prepares the caches and writes the run folder, every rank
// trains its share of each step, and only rank 0 prints.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "jp/av2/dataset.h"
#include "jp/cli/command.h"
#include "jp/core/dir_lock.h"
#include "jp/core/interrupt.h"
#include "jp/core/log.h"
#include "jp/data/cache_builder.h"
#include "jp/models/device.h"
#include "jp/serialize/checkpoint.h"
#include "jp/serialize/file_digest.h"
#include "jp/train/communicator.h"
#include "jp/train/trainer.h"
#include "jp/train/warm_start.h"

namespace jp::cli {

namespace {

namespace fs = std::filesystem;

struct TrainOptions {
  std::string config;                // YAML file
  std::string data;                  // cache root, cache, or AV2 tree
  std::string out;                   // run folder
  std::vector<std::string> set;      // key=value overrides
  bool resume = false;
  std::string val_data;              // validation data given apart (cache or AV2 folder)
  bool no_val = false;               // train without validation, on purpose
  std::string init;                  // warm start from this checkpoint's weights
  bool init_partial = false;         // only the tensors that match by name and shape
  std::string device;                // overrides run.device
  int threads = -1;                  // overrides run.threads
  std::string dist_backend = "auto";  // auto | gloo | nccl
  double dist_timeout_s = 1800;      // rendezvous and collective timeout
};

int run_train(const TrainOptions& options) {
  install_interrupt_handler();  // Ctrl-C stops between steps and names the last good checkpoint
  const fs::path run_dir = options.out;
  std::vector<std::string> overrides = options.set;
  if (!options.device.empty()) overrides.push_back("run.device=" + options.device);
  if (options.no_val) overrides.push_back("data.validate=false");
  if (options.threads >= 0) overrides.push_back("run.threads=" + std::to_string(options.threads));

  if (!options.init.empty()) {
    if (options.resume) {
      throw CommandError("train: --init starts a new run and --resume continues one; give one");
    }
    overrides.push_back("init.checkpoint=" + options.init);
    if (options.init_partial) overrides.push_back("init.partial=true");
    // Recorded with the configuration (config.yaml, checkpoints): which file, which bytes.
    auto digest = serialize::sha256_file_hex(options.init);
    if (!digest) throw CommandError("--init: " + digest.error());
    overrides.push_back("init.sha256=" + *digest);
  } else if (options.init_partial) {
    throw CommandError("train: --init-partial needs --init FILE");
  }

  Expected<train::TrainConfig> config = Error("unset");
  if (options.resume) {
    const fs::path last = run_dir / train::kLastCheckpointName;
    auto checkpoint = serialize::load_checkpoint(last);
    if (!checkpoint) throw CommandError("--resume: " + checkpoint.error());
    if (!options.config.empty()) {
      log::warn("--resume: using the configuration stored in {}, not {}", last.string(),
                options.config);
    }
    config = train::load_train_config_text(checkpoint->config_text, last.string(), overrides);
  } else {
    if (options.config.empty()) throw CommandError("train: --config FILE is required");
    config = train::load_train_config(options.config, overrides);
  }
  if (!config) throw CommandError(config.error());
  // Without validation is a property of the run (data.validate, kept by --resume).
  const bool no_val = !config->data.validate;
  if (auto device = models::parse_device(config->run.device); !device) {
    throw CommandError("run.device: " + device.error());  // before any data or folder is touched
  }
  if (!config->init.checkpoint.empty() && !options.resume) {
    // The warm start must apply before anything is written: a missing, truncated or foreign
    // file is one line, and no run folder appears.
    if (Status usable = train::check_warm_start(*config); !usable) {
      throw CommandError(usable.message());
    }
  }

  // One rank of a data-parallel run when the torchrun variables are there.
  auto env = train::dist_env_from_environment();
  if (!env) throw CommandError(env.error());
  std::shared_ptr<train::Communicator> comm;
  if (env->has_value()) {
    if (!(options.dist_timeout_s > 0)) throw CommandError("--dist-timeout must be > 0 seconds");
    if ((*env)->rank > 0) log::set_level(log::Level::kWarn);  // rank 0 speaks for the run
    train::Communicator::Options comm_options;
    comm_options.backend = options.dist_backend;
    comm_options.timeout = std::chrono::milliseconds(
        static_cast<int64_t>(options.dist_timeout_s * 1000.0));
    torch::Device device(torch::kCPU);
    if (config->run.device != "cpu") {
      device = torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>((*env)->local_rank));
    }
    auto connected = train::Communicator::connect(**env, comm_options, device);
    if (!connected) throw CommandError(connected.error());
    comm = std::move(*connected);
  }
  const bool rank0 = !comm || comm->rank() == 0;

  // Validation data or the explicit choice to go without, found out before anything is written.
  const std::string no_validation =
      options.data + ": no validation split (a val/ folder beside train/); give --val-data DIR, "
      "or --no-val to train without validation (no best.ckpt)";
  if (!no_val && options.val_data.empty() && fs::exists(options.data)) {
    const fs::path data_dir = options.data;
    const bool has_val = !data::is_scene_cache(data_dir) &&
                         (data::is_scene_cache(data_dir / "val") || fs::is_directory(data_dir / "val"));
    if (!has_val) throw CommandError(no_validation);
  }

  // One writer per run folder (rank 0 writes it); a second `train --out` of the same folder is
  // refused here, before anything is written.
  DirLock run_lock;
  if (rank0) {
    auto lock = DirLock::acquire(run_dir, "run folder");
    if (!lock) throw CommandError(lock.error());
    run_lock = std::move(*lock);
  }

  const fs::path data_dir = options.data;
  train::Trainer::Data data;
  auto find_data = [&]() -> Status {
    if (!fs::exists(data_dir)) return Error(options.data + ": no such data folder");
    if (data::is_scene_cache(data_dir)) {
      data.train_cache = data_dir;  // one cache: training data only
    } else {
      auto cache = data::prepare_split_cache(data_dir, "train", run_dir / "cache", config->run.threads);
      if (!cache) return Error(cache.error());
      data.train_cache = *cache;
      if (data.train_cache.empty()) {
        return Error(options.data + ": neither a scene cache nor a folder with a train/ split");
      }
      if (options.val_data.empty() && !no_val) {
        auto val = data::prepare_split_cache(data_dir, "val", run_dir / "cache", config->run.threads);
        if (!val) return Error(val.error());
        data.val_cache = *val;
      }
    }
    if (!options.val_data.empty()) {
      auto val = data::prepare_cache(options.val_data, run_dir / "cache" / "val", config->run.threads);
      if (!val) return Error("--val-data: " + val.error());
      data.val_cache = *val;
    }
    // (Checked before the run folder was locked too; this covers a val/ that is no data set.)
    if (data.val_cache.empty() && !no_val) return Error(no_validation);
    if (!data.val_cache.empty() && no_val) {
      log::warn("train: --no-val: the validation data {} is not used", data.val_cache.string());
      data.val_cache.clear();
    }
    if (!data.val_cache.empty() &&
        fs::weakly_canonical(data.val_cache) == fs::weakly_canonical(data.train_cache)) {
      return Error(data.val_cache.string() + ": the validation data is the training data");
    }
    return {};
  };
  if (comm) {
    // Rank 0 builds the caches of an AV2 tree; the others then open them.
    Status found = rank0 ? find_data() : Status();
    if (auto agreed = comm->agree(found, "data preparation"); !agreed) {
      throw CommandError(agreed.message());
    }
    if (!rank0) found = find_data();
    if (!found) throw CommandError(found.message());
  } else if (Status found = find_data(); !found) {
    throw CommandError(found.message());
  }
  if (data.val_cache.empty() && rank0) {
    log::info("train: without validation (--no-val); best.ckpt is not written");
  }

  auto trainer = train::Trainer::create(*config, data, run_dir, options.resume, comm);
  if (!trainer) throw CommandError(trainer.error());
  auto summary = (*trainer)->run();
  if (!summary) throw run_error(summary.error());
  if (!rank0) return 0;
  const auto& last = summary->history.back();
  std::printf("trained %ld epochs into %s: last train loss %.4f", static_cast<long>(summary->epochs_done),
              run_dir.c_str(), last.train_loss);
  if (summary->best_epoch) {
    const auto& best = summary->history[static_cast<size_t>(*summary->best_epoch)];
    std::printf("; best epoch %ld: val brier-minFDE6 %.3f, minFDE6 %.3f, MR6 %.3f",
                static_cast<long>(*summary->best_epoch + 1), best.val.brier_fde_k,
                best.val.minfde_k, best.val.mr_k);
  }
  std::printf("\n");
  return 0;
}

}  // namespace

Command add_train_command(CLI::App& root) {
  auto options = std::make_shared<TrainOptions>();
  CLI::App* app = root.add_subcommand("train", "train a model on a scene cache or an AV2 tree");
  app->add_option("--config", options->config, "YAML configuration (configs/*.yaml)");
  app->add_option("--data", options->data, "cache root, scene cache, or AV2 tree with train/ val/")
      ->required();
  app->add_option("--out", options->out, "run folder (checkpoints, metrics, config)")->required();
  app->add_option("--set", options->set, "override a configuration key: key=value (repeatable)");
  app->add_flag("--resume", options->resume, "continue the run in --out from its last.ckpt");
  app->add_option("--val-data", options->val_data,
                  "validation data: a scene cache or AV2 folder (default: the val/ split of --data)");
  app->add_option("--init", options->init,
                  "start from the weights of this checkpoint (jointpred, SIMPL .ckpt or plain .pt; "
                  "same architecture), with a fresh optimizer and schedule");
  app->add_flag("--init-partial", options->init_partial,
                "with --init: load the tensors whose name and shape match (another architecture) "
                "and report what was loaded, new and ignored");
  app->add_flag("--no-val", options->no_val,
                "train without validation (no best.ckpt; data.validate=false, which --resume "
                "keeps); needed when --data has no val/ split");
  app->add_option("--device", options->device, "cpu, cuda or cuda:N (run.device)");
  app->add_option("--threads", options->threads, "torch + OpenBLAS threads (run.threads)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--dist-backend", options->dist_backend,
                  "data-parallel backend under torchrun variables: auto, gloo or nccl")
      ->check(CLI::IsMember({"auto", "gloo", "nccl"}));
  app->add_option("--dist-timeout", options->dist_timeout_s,
                  "seconds a rank waits for the others (rendezvous, collectives)");
  return {app, [options] { return run_train(*options); }};
}

}  // namespace jp::cli
