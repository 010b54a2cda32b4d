#include "jp/train/communicator.h"

// The c10d headers hide the Gloo (and NCCL) process groups behind the defines the LibTorch was
// built with; Debian's libtorch_cpu has Gloo, a CUDA LibTorch also NCCL (JP_WITH_NCCL).
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO
#endif
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#if defined(JP_WITH_NCCL)
#ifndef USE_C10D_NCCL
#define USE_C10D_NCCL
#endif
#if __has_include(<torch/csrc/distributed/c10d/nccl2/ProcessGroupNCCL.hpp>)
#include <torch/csrc/distributed/c10d/nccl2/ProcessGroupNCCL.hpp>  // LibTorch 2.16
#else
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif
#endif

#include <torch/torch.h>
#include <torch/version.h>

#include <cstdlib>
#include <limits>

#include "jp/core/log.h"

namespace jp::train {

namespace {

// The first line of an exception's message, without c10's backtrace.
std::string one_line(const std::exception& e) {
  std::string text;
  if (const auto* c10_error = dynamic_cast<const c10::Error*>(&e)) {
    text = c10_error->what_without_backtrace();
  } else {
    text = e.what();
  }
  const size_t end = text.find('\n');
  if (end != std::string::npos) text.resize(end);
  return text;
}

Expected<int> env_int(const char* name, int fallback, int min_value, int max_value) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return fallback;
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || value < min_value || value > max_value) {
    return Error("environment " + std::string(name) + "='" + text + "': not an integer in [" +
                 std::to_string(min_value) + ", " + std::to_string(max_value) + "]");
  }
  return static_cast<int>(value);
}

bool is_loopback(const std::string& host) {
  return host == "localhost" || host.rfind("127.", 0) == 0 || host == "::1";
}

}  // namespace

Expected<std::optional<DistEnv>> dist_env_from_environment() {
  const char* world = std::getenv("WORLD_SIZE");
  if (world == nullptr || *world == '\0') return std::optional<DistEnv>{};
  DistEnv env;
  constexpr int kMaxRanks = 1 << 20;
  JP_ASSIGN_OR_RETURN(env.world_size, env_int("WORLD_SIZE", 1, 1, kMaxRanks));
  if (std::getenv("RANK") == nullptr) return Error("environment: WORLD_SIZE is set but RANK is not");
  JP_ASSIGN_OR_RETURN(env.rank, env_int("RANK", 0, 0, env.world_size - 1));
  JP_ASSIGN_OR_RETURN(env.local_world_size, env_int("LOCAL_WORLD_SIZE", 1, 1, env.world_size));
  JP_ASSIGN_OR_RETURN(env.local_rank, env_int("LOCAL_RANK", 0, 0, env.world_size - 1));
  if (std::getenv("LOCAL_WORLD_SIZE") == nullptr) {
    // torchrun always sets it; without it assume every rank shares this machine.
    env.local_world_size = env.world_size;
  }
  if (env.local_rank >= env.local_world_size) {
    return Error("environment: LOCAL_RANK=" + std::to_string(env.local_rank) +
                 " is not below LOCAL_WORLD_SIZE=" + std::to_string(env.local_world_size));
  }
  if (const char* addr = std::getenv("MASTER_ADDR"); addr != nullptr && *addr != '\0') {
    env.master_addr = addr;
  } else if (env.world_size > 1) {
    return Error("environment: WORLD_SIZE=" + std::to_string(env.world_size) +
                 " but MASTER_ADDR is not set");
  }
  JP_ASSIGN_OR_RETURN(env.master_port, env_int("MASTER_PORT", 29500, 1, 65535));
  return std::optional<DistEnv>(env);
}

std::vector<std::pair<size_t, size_t>> plan_buckets(const std::vector<torch::Tensor>& tensors,
                                                    int64_t bucket_bytes) {
  std::vector<std::pair<size_t, size_t>> buckets;
  size_t begin = 0;
  int64_t bytes = 0;
  for (size_t i = 0; i < tensors.size(); ++i) {
    const int64_t size = tensors[i].numel() * static_cast<int64_t>(tensors[i].element_size());
    const bool same_kind = i == begin || (tensors[i].scalar_type() == tensors[begin].scalar_type() &&
                                          tensors[i].device() == tensors[begin].device());
    if (i > begin && (!same_kind || bytes + size > bucket_bytes)) {
      buckets.emplace_back(begin, i);
      begin = i;
      bytes = 0;
    }
    bytes += size;
  }
  if (begin < tensors.size()) buckets.emplace_back(begin, tensors.size());
  return buckets;
}

// LibTorch 2 split the process group into a front (c10d::ProcessGroup) and per-device backends;
// Gloo and NCCL are backends there, with the same broadcast / allreduce / barrier calls we use.
#if TORCH_VERSION_MAJOR >= 2
using GroupBase = c10d::Backend;
#else
using GroupBase = c10d::ProcessGroup;
#endif
#if defined(JP_WITH_NCCL)
#if __has_include(<torch/csrc/distributed/c10d/nccl2/ProcessGroupNCCL.hpp>)
using NcclGroup = c10d::nccl2::ProcessGroupNCCL;
#else
using NcclGroup = c10d::ProcessGroupNCCL;
#endif
#endif

struct Communicator::Impl {
  torch::Device device{torch::kCPU};
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<GroupBase> group;
};

Communicator::Communicator(DistEnv env, Options options, std::string backend,
                           std::unique_ptr<Impl> impl)
    : env_(std::move(env)), options_(options), backend_(std::move(backend)), impl_(std::move(impl)) {}

Communicator::~Communicator() = default;

Expected<std::unique_ptr<Communicator>> Communicator::connect(const DistEnv& env,
                                                              const Options& options,
                                                              torch::Device device) {
  std::string backend = options.backend;
  if (backend == "auto") backend = device.is_cuda() ? "nccl" : "gloo";
  if (backend != "gloo" && backend != "nccl") {
    return Error("distributed backend '" + options.backend + "': not one of auto, gloo, nccl");
  }
#if !defined(JP_WITH_NCCL)
  if (backend == "nccl") {
    return Error("distributed backend nccl: this build has no NCCL (its LibTorch has no CUDA); "
                 "use --dist-backend gloo");
  }
#endif
  if (backend == "nccl" && !device.is_cuda()) {
    return Error("distributed backend nccl needs a CUDA device (run.device)");
  }
  if (options.bucket_bytes < 1) return Error("distributed bucket size must be >= 1 byte");
  auto impl = std::make_unique<Impl>();
  impl->device = device;
  const std::string where = env.master_addr + ":" + std::to_string(env.master_port);
  try {
    c10d::TCPStoreOptions store_options;
    store_options.port = static_cast<uint16_t>(env.master_port);
    store_options.isServer = env.rank == 0;
    store_options.numWorkers = static_cast<size_t>(env.world_size);
    store_options.waitWorkers = true;
    store_options.timeout = options.timeout;
    impl->store = c10::make_intrusive<c10d::TCPStore>(env.master_addr, store_options);
  } catch (const std::exception& e) {
    return Error("rank " + std::to_string(env.rank) + ": rendezvous at " + where +
                 " failed: " + one_line(e));
  }
  try {
    if (backend == "gloo") {
      auto gloo_options = c10d::ProcessGroupGloo::Options::create(options.timeout);
      if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname != nullptr && *ifname) {
        gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
      } else if (is_loopback(env.master_addr)) {
        gloo_options->devices.push_back(
            c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
      } else {
        gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
      }
      gloo_options->threads = 2;
      impl->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl->store, env.rank,
                                                                env.world_size, gloo_options);
    } else {
#if defined(JP_WITH_NCCL)
      // Without blocking waits NCCL ignores the timeout; a dead peer would hang the others.
      setenv("NCCL_BLOCKING_WAIT", "1", /*overwrite=*/0);
      auto nccl_options = NcclGroup::Options::create();
      nccl_options->timeout = options.timeout;
      impl->group =
          c10::make_intrusive<NcclGroup>(impl->store, env.rank, env.world_size, nccl_options);
#endif
    }
  } catch (const std::exception& e) {
    return Error("rank " + std::to_string(env.rank) + ": process group " + backend + " via " +
                 where + " failed: " + one_line(e));
  }
  log::debug("rank {}/{}: {} process group via {}", env.rank, env.world_size, backend, where);
  return std::unique_ptr<Communicator>(
      new Communicator(env, options, std::move(backend), std::move(impl)));
}

Status Communicator::run_collective(const std::string& what, const std::function<void()>& body) {
  try {
    body();
    return {};
  } catch (const std::exception& e) {
    return Error("rank " + std::to_string(env_.rank) + ": " + what + " failed: " + one_line(e) +
                 " (another rank exited, or did not answer within " +
                 std::to_string(options_.timeout.count() / 1000) + " s)");
  }
}

namespace {

// Runs `op` on each bucket of `tensors`: one tensor is used in place when it is contiguous,
// several are flattened into one buffer and copied back.
void for_each_bucket(const std::vector<torch::Tensor>& tensors, int64_t bucket_bytes,
                     const std::function<void(std::vector<at::Tensor>&)>& op) {
  for (const auto& [begin, end] : plan_buckets(tensors, bucket_bytes)) {
    if (end - begin == 1 && tensors[begin].is_contiguous()) {
      std::vector<at::Tensor> one{tensors[begin]};
      op(one);
      continue;
    }
    std::vector<torch::Tensor> flat_parts;
    for (size_t i = begin; i < end; ++i) flat_parts.push_back(tensors[i].reshape({-1}));
    std::vector<at::Tensor> buffer{torch::cat(flat_parts)};
    op(buffer);
    int64_t offset = 0;
    for (size_t i = begin; i < end; ++i) {
      const int64_t n = tensors[i].numel();
      tensors[i].copy_(buffer[0].narrow(0, offset, n).view_as(tensors[i]));
      offset += n;
    }
  }
}

}  // namespace

Status Communicator::broadcast(const std::vector<torch::Tensor>& tensors, const std::string& what,
                               int root) {
  torch::NoGradGuard no_grad;
  return run_collective(what, [&] {
    for_each_bucket(tensors, options_.bucket_bytes, [&](std::vector<at::Tensor>& bucket) {
      c10d::BroadcastOptions opts;
      opts.rootRank = root;
      impl_->group->broadcast(bucket, opts)->wait(options_.timeout);
    });
  });
}

Status Communicator::all_reduce_sum(const std::vector<torch::Tensor>& tensors,
                                    const std::string& what) {
  torch::NoGradGuard no_grad;
  return run_collective(what, [&] {
    for_each_bucket(tensors, options_.bucket_bytes, [&](std::vector<at::Tensor>& bucket) {
      impl_->group->allreduce(bucket)->wait(options_.timeout);
    });
  });
}

Expected<std::vector<double>> Communicator::all_reduce_sum(const std::vector<double>& values,
                                                           const std::string& what) {
  if (values.empty()) return values;
  auto options = torch::TensorOptions().dtype(torch::kFloat64);
  auto host = torch::tensor(values, options);
  auto tensor = host.to(impl_->device);
  JP_RETURN_IF_ERROR(all_reduce_sum({tensor}, what));
  host = tensor.to(torch::kCPU);
  const double* data = host.data_ptr<double>();
  return std::vector<double>(data, data + values.size());
}

Expected<bool> Communicator::all_equal(uint64_t value, const std::string& what) {
  // MIN over [v, ~v] gives (min v, ~max v) in one collective; ~ reverses the order of int64
  // without overflow. The value is mapped to int64 order-preservingly first.
  const auto as_signed = static_cast<int64_t>(value ^ (uint64_t{1} << 63));
  auto tensor = torch::tensor({as_signed, ~as_signed}, torch::TensorOptions().dtype(torch::kInt64))
                    .to(impl_->device);
  JP_RETURN_IF_ERROR(run_collective(what, [&] {
    std::vector<at::Tensor> one{tensor};
    c10d::AllreduceOptions opts;
    opts.reduceOp = c10d::ReduceOp::MIN;
    impl_->group->allreduce(one, opts)->wait(options_.timeout);
  }));
  const auto host = tensor.to(torch::kCPU);
  const int64_t min_value = host[0].item<int64_t>();
  const int64_t max_value = ~host[1].item<int64_t>();
  return min_value == as_signed && max_value == as_signed;
}

Status Communicator::agree(const Status& status, const std::string& what) {
  std::vector<double> failed(static_cast<size_t>(env_.world_size), 0.0);
  if (!status.is_ok()) failed[static_cast<size_t>(env_.rank)] = 1.0;
  JP_ASSIGN_OR_RETURN(const auto all_failed, all_reduce_sum(failed, what));
  if (!status.is_ok()) return status;
  std::string ranks;
  for (size_t r = 0; r < all_failed.size(); ++r) {
    if (all_failed[r] > 0.5) ranks += (ranks.empty() ? "" : ", ") + std::to_string(r);
  }
  if (ranks.empty()) return {};
  return Error("rank " + std::to_string(env_.rank) + ": stopped, " + what + " failed on rank " +
               ranks + " (its own message says why)");
}

}  // namespace jp::train
