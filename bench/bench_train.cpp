// Training and joint-assembly cost next to the forward pass (1 thread: torch intra-op and
// OpenBLAS via jp::models::set_num_threads(1)).
//
// BM_TrainStep/<N_a>/<N_l>: one optimisation step of the full-size SIMPL (D = 128, four SFT
//   layers) on one scene with random inputs and targets: forward (train mode, the default fused
//   SFT path: its training function under autograd), SIMPL loss, backward, train::adam_step.
// BM_TrainFromCache/workers:W/width:D: training steps fed by data::BatchLoader from a scene cache
//   of the shared real scenes (16 batches of 16 drawn from them, flip augmentation on): at the
//   study's CPU width (D = 32, one SFT layer) the loader's cost inside training, workers:0 (collate
//   in the loop) against workers:1 (collated ahead on a worker thread, run.workers' default); at
//   width 128 the paper's SIMPL (the GPU check's training steps/s at batch 16).
// BM_TrainStep and BM_TrainStepPath report peak_mb, the step's peak resident memory above what was
//   resident before its first iteration (VmHWM after the run minus VmRSS before it, freed heap
//   returned first), and faults, the minor page faults per step after the first.
// BM_LinearTrain/...: one Linear layer's forward and backward, ATen against models::linear_train.
// BM_ActorNetTrain/...: ActorNet's forward and backward, ATen against the training kernels.
// BM_ForwardVsRecombine/<N_a>: eval-mode forward of one scene with N_a actors and 128 lane
//   tokens, and (counter recombine_us) the beam-search recombination of its scored actors'
//   marginal modes into 6 worlds; ratio = forward / recombination.
// --device cuda[:N] (bench_device.h): models, inputs and targets there (BM_TrainFromCache collates
//   into pinned memory and copies each batch over), the device synchronised at every clock
//   reading.
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <sys/resource.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "bench_device.h"
#include "jp/data/batch_loader.h"
#include "jp/joint/recombination.h"
#include "jp/losses/simpl_loss.h"
#include "jp/models/layers/packed_linear.h"
#include "jp/models/simpl/actor_net.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/models/threads.h"
#include "jp/train/adam_step.h"
#include "random_targets.h"
#include "shared_scenes.h"

namespace {

jp::data::SceneBatch random_scene(int64_t na, int64_t nl) {
  torch::manual_seed(na * 1000 + nl);
  jp::data::SceneBatch batch;
  batch.actors = torch::randn({na, 14, 48});
  batch.lanes = torch::randn({nl, 10, 16});
  auto rpe = torch::rand({5, na + nl, na + nl}) * 2 - 1;
  rpe[4] = torch::rand({na + nl, na + nl}) * 3;
  batch.rpe = {rpe};
  batch.num_actors = {na};
  batch.num_lanes = {nl};
  return batch.to(jp::bench::device());
}

// Resident memory in MB from /proc/self/status ("VmRSS" now, "VmHWM" the peak since the last
// reset_peak_rss()); -1 where it cannot be read.
double status_mb(const char* field) {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(field, 0) == 0) return std::stod(line.substr(std::strlen(field) + 1)) / 1024.0;
  }
  return -1;
}

// Minor page faults of the process so far (each a page the kernel had to map and zero).
double minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_minflt);
}

// Returns freed heap memory to the system and restarts the peak count at the resident size.
double reset_peak_rss() {
  malloc_trim(0);
  std::ofstream("/proc/self/clear_refs") << "5";
  return status_mb("VmRSS:");
}

// The optimizer step: the reference's own (torch's Adam::step(), as the reference runs it in
// Python) on the reference path, the trainer's one-pass train::adam_step otherwise.
void step(torch::optim::Adam& adam, jp::models::FusionPath path) {
  if (path == jp::models::FusionPath::kReference) {
    adam.step();
  } else {
    jp::train::adam_step(adam);
  }
}

// Runs optimisation steps of the full SIMPL with the SFT layers on `path` over one random scene
// and reports the time split forward (with the loss) / backward / Adam, ms per step.
void run_train_steps(benchmark::State& state, jp::models::FusionPath path, int64_t na, int64_t nl,
                     int threads = 1, bool actor_train_kernels = false) {
  jp::models::set_num_threads(threads);
  torch::manual_seed(0);
  jp::models::SimplModel model(jp::models::SimplOptions{}.fusion_path(path));
  model->actor_net->set_train_kernels(actor_train_kernels);
  model->train();
  model->to(jp::bench::device());
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(1e-3));
  const auto batch = random_scene(na, nl);
  const auto targets = jp::bench::random_targets(na);
  using Clock = std::chrono::steady_clock;
  double forward_s = 0, backward_s = 0, adam_s = 0;
  const double rss_before = reset_peak_rss();
  double faults_first = 0;
  const double faults_before = minor_faults();
  for (auto _ : state) {
    const auto t0 = Clock::now();
    const auto out = model->forward(batch);
    const auto terms = jp::losses::simpl_loss(out, targets);
    jp::bench::sync();
    const auto t1 = Clock::now();
    adam.zero_grad();
    terms.loss.backward();
    jp::bench::sync();
    const auto t2 = Clock::now();
    step(adam, path);
    benchmark::DoNotOptimize(terms.loss.item<float>());
    jp::bench::sync();
    const auto t3 = Clock::now();
    forward_s += std::chrono::duration<double>(t1 - t0).count();
    backward_s += std::chrono::duration<double>(t2 - t1).count();
    adam_s += std::chrono::duration<double>(t3 - t2).count();
    if (faults_first == 0) faults_first = minor_faults() - faults_before;
  }
  const double n = static_cast<double>(state.iterations());
  // Page faults per step after the first (which also faults Adam's state in): the pages a step
  // takes afresh from the kernel instead of reusing the heap's.
  if (n > 1) state.counters["faults"] = (minor_faults() - faults_before - faults_first) / (n - 1);
  state.counters["forward_ms"] = 1e3 * forward_s / n;
  state.counters["backward_ms"] = 1e3 * backward_s / n;
  state.counters["adam_ms"] = 1e3 * adam_s / n;
  // The step's peak memory above what was resident before it (model, inputs; Adam's state is
  // allocated in the first step and counted).
  state.counters["peak_mb"] = status_mb("VmHWM:") - rss_before;
  state.counters["scenes_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// The default options (the fused path, which falls back to the factorised maths under autograd).
void BM_TrainStep(benchmark::State& state) {
  run_train_steps(state, jp::models::SimplOptions{}.fusion_path(), state.range(0), state.range(1));
}
BENCHMARK(BM_TrainStep)
    ->Args({16, 64})
    ->Args({32, 128})
    ->Args({64, 256})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_TrainFromCache(benchmark::State& state) {
  static const jp::bench::SharedScenes shared = jp::bench::load_shared_scenes("jp-bench-train");
  if (!shared.error.empty()) {
    state.SkipWithError(("shared scenes: " + shared.error + " (set JP_SHARED_DIR)").c_str());
    return;
  }
  jp::data::SceneDatasetOptions options;
  options.augment = true;
  options.seed = 1;
  auto dataset = jp::data::SceneDataset::open(shared.cache_dir, options);
  if (!dataset) {
    state.SkipWithError(dataset.error().c_str());
    return;
  }
  const auto batches = jp::bench::random_batches(16, 16, dataset->size(), 7);
  jp::models::set_num_threads(1);
  torch::manual_seed(0);
  // Width 32 with one SFT layer (the study's), or the paper's SIMPL (width 128, four layers).
  const int64_t width = state.range(1);
  auto simpl = jp::models::SimplOptions{};
  if (width != 128) simpl.d_actor(width).d_lane(width).d_rpe(width).d_embed(width).n_scene_layer(1);
  jp::models::SimplModel model(simpl);
  model->train();
  model->to(jp::bench::device());
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(1e-3));
  jp::data::LoaderOptions loader_options;
  loader_options.workers = static_cast<int>(state.range(0));
  loader_options.collate.pin_memory = jp::bench::device().is_cuda();
  int64_t scenes = 0;
  for (auto _ : state) {
    jp::data::BatchLoader loader(*dataset, batches, loader_options);
    while (loader.remaining() > 0) {
      auto batch = loader.next();
      if (!batch) {
        state.SkipWithError(batch.error().c_str());
        return;
      }
      const auto inputs = batch->inputs.to(jp::bench::device());
      const auto targets = batch->targets.to(jp::bench::device());
      const auto out = model->forward(inputs);
      const auto terms = jp::losses::simpl_loss(out, targets);
      adam.zero_grad();
      terms.loss.backward();
      jp::train::adam_step(adam);
      scenes += batch->inputs.batch_size();
    }
    jp::bench::sync();
  }
  state.counters["scenes_per_s"] =
      benchmark::Counter(static_cast<double>(scenes), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TrainFromCache)
    ->ArgNames({"workers", "width"})
    ->Args({0, 32})
    ->Args({1, 32})
    ->Args({1, 128})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// BM_TrainStepPath/<path>/<N_a>/<N_l>/<threads>: the same step with the SFT layers on path 0
// (reference: the reference's own [N, N, 3D] maths, in process, and torch's Adam::step), 1
// (factorized: the same maths as ATen ops under autograd) or 2 (fused: the pair chain as one
// autograd function, the trainer's default), or 3 (fused with ActorNet on its training kernels,
// layers/conv1d_train.h, off by default: ActorNetImpl::set_train_kernels), at 1 or 2 threads, and
// BM_ForwardFused: the
// eval-mode fused inference forward of the same scene, for the ratios of the training issue
// (training step / reference step, training step / inference forward).
jp::models::FusionPath path_of(int64_t arg) {
  return arg == 0   ? jp::models::FusionPath::kReference
         : arg == 1 ? jp::models::FusionPath::kFactorized
                    : jp::models::FusionPath::kFused;
}

std::string path_label(int64_t arg) {
  return arg == 3 ? "fused, ActorNet training kernels" : jp::models::to_string(path_of(arg));
}

void BM_TrainStepPath(benchmark::State& state) {
  run_train_steps(state, path_of(state.range(0)), state.range(1), state.range(2),
                  static_cast<int>(state.range(3)), state.range(0) == 3);
  jp::models::set_num_threads(1);
  state.SetLabel(path_label(state.range(0)));
}
BENCHMARK(BM_TrainStepPath)
    ->ArgsProduct({{0, 1, 2}, {16}, {64}, {1}})
    ->ArgsProduct({{0, 1, 2}, {32}, {128}, {1}})
    ->ArgsProduct({{0, 1, 2}, {64}, {256}, {1}})
    ->Args({2, 16, 64, 2})
    ->Args({2, 32, 128, 2})
    ->Args({2, 64, 256, 2})
    ->ArgsProduct({{3}, {16}, {64}, {1, 2}})
    ->ArgsProduct({{3}, {64}, {256}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// BM_TrainStepReal/<path>/<threads>: the golden learning curve's step, on the shared real scenes:
// one full batch of the four curve scenes (08a8b0c9, 0a0a2bb7, 194e339a, 24520ce8; 15-20 actors
// and 58-75 lanes each), eval mode (no dropout), SIMPL loss, backward, Adam, with the SFT layers
// on path 0 (reference, in process, torch's Adam::step), 1 (factorized), 2 (fused, the
// trainer's default) or 3 (fused, ActorNet on its training kernels), at 1 or 2 threads. Counter
// python_ms: the median `seconds` of the reference's own Python step on that batch
// (golden/training/reference_curve_4dev.jsonl, another run on this machine class). BM_ForwardReal:
// the fused inference forward of the same batch.
struct RealBatch {
  std::optional<jp::data::CollatedBatch> batch;
  std::string error;
};

const RealBatch& real_batch() {
  static const RealBatch real = [] {
    RealBatch out;
    static const jp::bench::SharedScenes shared = jp::bench::load_shared_scenes("jp-bench-real");
    if (!shared.error.empty()) {
      out.error = "shared scenes: " + shared.error + " (set JP_SHARED_DIR)";
      return out;
    }
    auto dataset = jp::data::SceneDataset::open(shared.cache_dir, {});
    if (!dataset) {
      out.error = dataset.error();
      return out;
    }
    std::vector<int64_t> indices;
    for (const char* prefix : {"08a8b0c9", "0a0a2bb7", "194e339a", "24520ce8"}) {
      for (size_t i = 0; i < shared.scenarios.size(); ++i) {
        if (shared.scenarios[i].scenario.scenario_id.rfind(prefix, 0) == 0) {
          indices.push_back(static_cast<int64_t>(i));
        }
      }
    }
    if (indices.size() != 4) {
      out.error = "the four curve scenes are not all in the shared data";
      return out;
    }
    auto batch = dataset->collate_with_targets(indices);
    if (!batch) {
      out.error = batch.error();
      return out;
    }
    out.batch = std::move(batch).value();
    return out;
  }();
  return real;
}

double python_step_ms() {
  std::vector<double> python;
  std::ifstream curve(jp::bench::shared_root() / "golden" / "training" /
                      "reference_curve_4dev.jsonl");
  for (std::string line; std::getline(curve, line);) {
    const auto key = line.find("\"seconds\": ");
    if (key != std::string::npos) python.push_back(std::stod(line.substr(key + 11)));
  }
  if (python.empty()) return -1;
  std::sort(python.begin(), python.end());
  return 1e3 * python[python.size() / 2];
}

void BM_TrainStepReal(benchmark::State& state) {
  const auto& real = real_batch();
  if (!real.batch) {
    state.SkipWithError(real.error.c_str());
    return;
  }
  const auto path = path_of(state.range(0));
  jp::models::set_num_threads(static_cast<int>(state.range(1)));
  torch::manual_seed(0);
  jp::models::SimplModel model(jp::models::SimplOptions{}.fusion_path(path));
  model->actor_net->set_train_kernels(state.range(0) == 3);
  model->eval();  // no dropout: the steps are deterministic
  model->to(jp::bench::device());
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(1e-3));
  const auto inputs = real.batch->inputs.to(jp::bench::device());
  const auto targets = real.batch->targets.to(jp::bench::device());
  for (auto _ : state) {
    const auto out = model->forward(inputs);
    const auto terms = jp::losses::simpl_loss(out, targets);
    adam.zero_grad();
    terms.loss.backward();
    step(adam, path);
    benchmark::DoNotOptimize(terms.loss.item<float>());
    jp::bench::sync();
  }
  jp::models::set_num_threads(1);
  if (const double python = python_step_ms(); python > 0) state.counters["python_ms"] = python;
  state.SetLabel(path_label(state.range(0)));
}
BENCHMARK(BM_TrainStepReal)
    ->Args({0, 1})
    ->Args({1, 1})
    ->Args({2, 1})
    ->Args({2, 2})
    ->Args({3, 1})
    ->Args({3, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_ForwardReal(benchmark::State& state) {
  const auto& real = real_batch();
  if (!real.batch) {
    state.SkipWithError(real.error.c_str());
    return;
  }
  jp::models::set_num_threads(1);
  torch::manual_seed(0);
  jp::models::SimplModel model;
  model->to(jp::bench::device());
  model->prepare_inference();
  const auto inputs = real.batch->inputs.to(jp::bench::device());
  c10::InferenceMode inference;
  for (auto _ : state) {
    const auto out = model->forward(inputs);
    benchmark::DoNotOptimize(out.trajectories.data_ptr<float>());
    jp::bench::sync();
  }
}
BENCHMARK(BM_ForwardReal)->Unit(benchmark::kMillisecond)->UseRealTime();

// BM_AdamStep/<impl>/<threads>: the optimizer step alone over the full SIMPL's 2.65 M parameters
// with random gradients: impl 0 torch::optim::Adam::step(), 1 train::adam_step (one pass over all
// parameters' elements, split over the threads as one range).
void BM_AdamStep(benchmark::State& state) {
  jp::models::set_num_threads(static_cast<int>(state.range(1)));
  torch::manual_seed(0);
  jp::models::SimplModel model;
  for (auto& p : model->parameters()) p.mutable_grad() = torch::randn_like(p);
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(1e-3));
  for (auto _ : state) {
    if (state.range(0) == 0) {
      adam.step();
    } else {
      jp::train::adam_step(adam);
    }
  }
  jp::models::set_num_threads(1);
  state.SetLabel(state.range(0) == 0 ? "torch Adam::step" : "train::adam_step");
}
BENCHMARK(BM_AdamStep)
    ->Args({0, 1})
    ->Args({1, 1})
    ->Args({1, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// BM_ActorNetTrain/<impl>/<N_a>/<threads>: the full ActorNet's forward and backward (a weighted
// sum of squares of its output as the loss, every parameter's gradient) for N_a actors of 48
// steps: impl 0 the ATen modules (oneDNN's convolutions), 1 the channels-last training kernels
// (layers/conv1d_train.h). Counters: forward_ms and backward_ms per step.
void BM_ActorNetTrain(benchmark::State& state) {
  jp::models::set_num_threads(static_cast<int>(state.range(2)));
  torch::manual_seed(0);
  jp::models::ActorNet net(jp::models::ActorNetOptions{});
  net->set_inference_kernels(state.range(0) == 1);
  net->set_train_kernels(state.range(0) == 1);
  const auto x = torch::randn({state.range(1), 14, 48});
  const auto weights = torch::linspace(-1, 2, 128);
  if (state.range(0) == 1 && !net->train_kernels_applicable(x)) {
    state.SkipWithError("the training kernels do not apply");
    return;
  }
  using Clock = std::chrono::steady_clock;
  double forward_s = 0, backward_s = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    const auto loss = (net(x) * weights).square().sum();
    const auto t1 = Clock::now();
    net->zero_grad();
    loss.backward();
    const auto t2 = Clock::now();
    forward_s += std::chrono::duration<double>(t1 - t0).count();
    backward_s += std::chrono::duration<double>(t2 - t1).count();
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["forward_ms"] = 1e3 * forward_s / n;
  state.counters["backward_ms"] = 1e3 * backward_s / n;
  state.SetLabel(state.range(0) == 1 ? "kernels" : "aten");
}
BENCHMARK(BM_ActorNetTrain)
    ->ArgsProduct({{0, 1}, {16, 64}, {1}})
    ->ArgsProduct({{0, 1}, {64}, {2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// BM_LinearTrain/<impl>/<M>/<K>/<N>/<threads>: one Linear layer's forward and backward (y = x W^T
// + b, the gradients of x, W and b) for M rows: impl 0 ATen (at::linear and its autograd:
// OpenBLAS, which jp::models::set_num_threads keeps at one thread), 1 models::linear_train (the
// packed kernels). Shapes: the SFT layers' FFN at 80 tokens (128 -> 256, 256 -> 128), a lane MLP
// layer over 64 lanes x 10 points (64 -> 128), and 2048 rows of 128 -> 128 at 1 and 2 threads.
void BM_LinearTrain(benchmark::State& state) {
  jp::models::set_num_threads(static_cast<int>(state.range(4)));
  torch::manual_seed(0);
  const int64_t m = state.range(1), k = state.range(2), n = state.range(3);
  auto x = torch::randn({m, k}).requires_grad_(true);
  auto w = (torch::randn({n, k}) / std::sqrt(static_cast<double>(k))).requires_grad_(true);
  auto b = torch::randn({n}).requires_grad_(true);
  const auto dy = torch::randn({m, n});
  const bool ours = state.range(0) == 1;
  for (auto _ : state) {
    auto y = ours ? jp::models::linear_train(x, w, b) : at::linear(x, w, b);
    y.backward(dy);
    benchmark::DoNotOptimize(w.grad().data_ptr<float>());
    x.mutable_grad().reset();
    w.mutable_grad().reset();
    b.mutable_grad().reset();
  }
  const double flops = 6.0 * static_cast<double>(m * k * n);
  state.counters["gflops"] = benchmark::Counter(
      flops * 1e-9 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(ours ? "linear_train" : "aten");
}
BENCHMARK(BM_LinearTrain)
    ->ArgsProduct({{0, 1}, {80}, {128}, {256}, {1}})
    ->ArgsProduct({{0, 1}, {80}, {256}, {128}, {1}})
    ->ArgsProduct({{0, 1}, {640}, {64}, {128}, {1}})
    ->ArgsProduct({{0, 1}, {2048}, {128}, {128}, {1, 2}})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

void BM_ForwardFused(benchmark::State& state) {
  jp::models::set_num_threads(1);
  const int64_t na = state.range(0), nl = state.range(1);
  torch::manual_seed(0);
  jp::models::SimplModel model;
  model->to(jp::bench::device());
  model->prepare_inference();
  const auto batch = random_scene(na, nl);
  c10::InferenceMode inference;
  for (auto _ : state) {
    const auto out = model->forward(batch);
    benchmark::DoNotOptimize(out.trajectories.data_ptr<float>());
    jp::bench::sync();
  }
}
BENCHMARK(BM_ForwardFused)
    ->Args({16, 64})
    ->Args({32, 128})
    ->Args({64, 256})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_ForwardVsRecombine(benchmark::State& state) {
  jp::models::set_num_threads(1);
  const int64_t na = state.range(0);
  torch::manual_seed(0);
  static jp::models::SimplModel model = [] {
    jp::models::SimplModel m;
    m->to(jp::bench::device());
    m->prepare_inference();
    return m;
  }();
  const auto batch = random_scene(na, 128);
  // All actors scored (the worst case for the recombination).
  std::mt19937_64 rng(na);
  std::vector<double> probs(static_cast<size_t>(na * 6));
  for (int64_t a = 0; a < na; ++a) {
    double sum = 0;
    for (int k = 0; k < 6; ++k)
      sum += probs[static_cast<size_t>(a * 6 + k)] = std::uniform_real_distribution<>(0.01, 1)(rng);
    for (int k = 0; k < 6; ++k) probs[static_cast<size_t>(a * 6 + k)] /= sum;
  }
  double recombine_s = 0;
  int64_t runs = 0;
  for (auto _ : state) {
    {
      c10::InferenceMode inference;
      benchmark::DoNotOptimize(model->forward(batch).probs.data_ptr<float>());
      jp::bench::sync();
    }
    const auto t0 = std::chrono::steady_clock::now();
    const auto worlds = jp::joint::top_k_joint_modes(probs, static_cast<int>(na), 6, 6);
    recombine_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    benchmark::DoNotOptimize(worlds.data());
    ++runs;
  }
  const double recombine_us = recombine_s / static_cast<double>(runs) * 1e6;
  state.counters["recombine_us"] = recombine_us;
}
BENCHMARK(BM_ForwardVsRecombine)
    ->Arg(2)
    ->Arg(10)
    ->Arg(30)
    ->Arg(60)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) { return jp::bench::run_benchmarks(argc, argv); }
