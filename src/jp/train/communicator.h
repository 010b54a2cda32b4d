// Multi-process data parallelism on LibTorch's c10d engine (the layer under PyTorch's DDP):
// rendezvous through c10d::TCPStore, a Gloo process group on the CPU (NCCL on CUDA where the
// LibTorch has it), and the few collectives the trainer needs: a broadcast of the parameters
// and buffers, a bucketed (flattened) all-reduce of the gradients, small all-reduces of counts
// and metrics, and an "agree" step that turns one rank's failure into a clean stop of all.
//
// Every collective has a timeout (Options::timeout); a peer that exits closes its connections,
// which Gloo reports at once. Failures come back as Error (one line, naming the operation and
// this rank), never as a hang or an uncaught exception.
#pragma once

#include <torch/types.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "jp/core/status.h"

namespace jp::train {

// The torchrun environment of one process.
struct DistEnv {
  int rank = 0;             // RANK
  int world_size = 1;       // WORLD_SIZE
  int local_rank = 0;       // LOCAL_RANK (GPU index on its machine)
  int local_world_size = 1; // LOCAL_WORLD_SIZE (ranks on this machine; threads are shared)
  std::string master_addr = "127.0.0.1";  // MASTER_ADDR
  int master_port = 29500;  // MASTER_PORT
};

// Reads RANK, WORLD_SIZE, LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR, MASTER_PORT. nullopt when
// WORLD_SIZE is unset (a plain single process); an error naming the variable when one is
// malformed or inconsistent (RANK >= WORLD_SIZE, a port outside 1..65535, ...).
Expected<std::optional<DistEnv>> dist_env_from_environment();

class Communicator {
 public:
  struct Options {
    std::string backend = "auto";  // auto (nccl for a CUDA device, else gloo) | gloo | nccl
    std::chrono::milliseconds timeout{std::chrono::minutes(30)};  // rendezvous and collectives
    int64_t bucket_bytes = 25 << 20;  // gradient all-reduce bucket size (DDP's default)
  };

  // Joins the group: rank 0 hosts the TCPStore at MASTER_ADDR:MASTER_PORT, every rank connects
  // and builds the process group. `device`: where the tensors passed to the collectives live.
  static Expected<std::unique_ptr<Communicator>> connect(const DistEnv& env, const Options& options,
                                                         torch::Device device);
  ~Communicator();
  Communicator(const Communicator&) = delete;
  Communicator& operator=(const Communicator&) = delete;

  int rank() const { return env_.rank; }
  int world_size() const { return env_.world_size; }
  const DistEnv& env() const { return env_; }
  const std::string& backend() const { return backend_; }
  int64_t bucket_bytes() const { return options_.bucket_bytes; }

  // Copies rank `root`'s tensors into every rank's (same shapes and dtypes on every rank;
  // flattened into buckets per dtype).
  Status broadcast(const std::vector<torch::Tensor>& tensors, const std::string& what, int root = 0);
  // Replaces each tensor by its sum over the ranks, in place. The tensors are flattened into
  // buckets of at most bucket_bytes (per dtype), one collective per bucket.
  Status all_reduce_sum(const std::vector<torch::Tensor>& tensors, const std::string& what);
  // Sums of host values over the ranks (float64).
  Expected<std::vector<double>> all_reduce_sum(const std::vector<double>& values,
                                               const std::string& what);
  // Whether every rank holds the same 64-bit value (e.g. a configuration hash).
  Expected<bool> all_equal(uint64_t value, const std::string& what);
  // Every rank reports whether its part of a step succeeded; when one failed, every rank gets an
  // Error (the failed rank its own `status`, the others one naming the failed ranks).
  Status agree(const Status& status, const std::string& what);

 private:
  struct Impl;
  Communicator(DistEnv env, Options options, std::string backend, std::unique_ptr<Impl> impl);
  Status run_collective(const std::string& what, const std::function<void()>& body);

  DistEnv env_;
  Options options_;
  std::string backend_;
  std::unique_ptr<Impl> impl_;
};

// Flattening used by the bucketed collectives, exposed for tests: consecutive runs of tensors
// of one dtype whose total size stays within `bucket_bytes` (a tensor larger than that is a bucket
// of its own). Returns the index ranges [begin, end).
std::vector<std::pair<size_t, size_t>> plan_buckets(const std::vector<torch::Tensor>& tensors,
                                                    int64_t bucket_bytes);

}  // namespace jp::train
