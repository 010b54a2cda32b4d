// SIMPL model benchmarks (1 thread: torch intra-op, inter-op and OpenBLAS, via
// jp::models::set_num_threads(1)). Eval mode, torch::InferenceMode, default-initialised weights
// (the time does not depend on them).
//
// BM_SimplForward/<path>/<N_a>/<N_l>: the forward pass of one scene with random inputs over the
//   grid of simpl-spec.md §9 Table 1; counters: per-stage times (ms) of the same run, the
//   reference's 1/1 median (ref_ms) and the speed-up ref_ms / ours.
// BM_SimplForwardScene/<path>/<id>: the forward on the golden inputs of each shared scenario
//   (../shared/golden/scenes, or JP_SHARED_DIR); ref_ms = docs/simpl-spec.md §9 Table 3 column (c).
// BM_SimplForwardVsReferencePath/...: the same grid and scenes, the reference path and the fused
//   path alternating in one loop; path_ratio = reference path / fused on the same machine state.
// BM_SimplForwardBatch/<B>/<N_a>/<N_l>: the default forward of B such scenes in one batch;
//   counter ms_per_scene (B = 1 and 16: the GPU check's "forward time per scene").
// BM_SimplForwardIsa/<isa>/<N_a>/<N_l>: the fused forward with the packed kernels of each ISA this
//   CPU has (avx512-bf16: the GEMMs on bfloat16 inputs, PredictorOptions::precision "bf16").
// BM_ActorNetKernelsVsAten/<N_a>: ActorNet alone, its channels-last CPU kernels and the ATen
//   modules alternately in one loop; ratio = ATen / kernels.
// Paths: fused (default, tiled in-cache SFT kernels), factorized (ATen, split projection +
// folded K/V), reference (literal concat + MultiheadAttention, as the Python code).
// --device cuda[:N] (bench_device.h) runs model and inputs there (the fused CPU kernels fall back
// to the ATen maths on CUDA tensors); every timed region ends with a device synchronisation.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "bench_device.h"
#include "jp/models/layers/sft_kernels.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/models/threads.h"
#include "jp/serialize/format/torch_archive.h"
#include "jp/serialize/tensor_value.h"

#ifndef JP_SOURCE_DIR
#error "JP_SOURCE_DIR must be defined by the build"
#endif

namespace {

using jp::models::FusionPath;

std::filesystem::path shared_dir() {
  if (const char* env = std::getenv("JP_SHARED_DIR"); env != nullptr && *env != '\0') return env;
  return std::filesystem::path(JP_SOURCE_DIR).parent_path() / "shared";
}

jp::models::SimplModel& model() {
  static jp::models::SimplModel instance = [] {
    torch::manual_seed(0);
    jp::models::SimplModel m;
    m->to(jp::bench::device());
    m->prepare_inference();
    return m;
  }();
  return instance;
}

jp::data::SceneBatch random_scene(int64_t na, int64_t nl) {
  torch::manual_seed(na * 1000 + nl);
  jp::data::SceneBatch batch;
  batch.actors = torch::randn({na, 14, 48});
  batch.lanes = torch::randn({nl, 10, 16});
  batch.rpe = {torch::rand({5, na + nl, na + nl})};
  batch.num_actors = {na};
  batch.num_lanes = {nl};
  return batch.to(jp::bench::device());
}

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// One forward, stage by stage (exactly what SimplModel::forward does).
void forward_by_stage(const jp::data::SceneBatch& batch, double stage_ms[4]) {
  auto& m = model();
  auto t = Clock::now();
  auto actors = m->actor_net(batch.actors);
  jp::bench::sync();
  stage_ms[0] += ms_since(t);
  t = Clock::now();
  auto lanes = m->lane_net(batch.lanes);
  jp::bench::sync();
  stage_ms[1] += ms_since(t);
  t = Clock::now();
  auto fused = m->fusion_net(actors, lanes, batch.rpe, batch.num_actors, batch.num_lanes);
  jp::bench::sync();
  stage_ms[2] += ms_since(t);
  t = Clock::now();
  jp::models::EncoderOutput encoded{fused.actors, {}, batch.num_actors, batch.num_lanes};
  auto out = m->pred_net->forward(encoded);
  benchmark::DoNotOptimize(out.trajectories.data_ptr());
  jp::bench::sync();
  stage_ms[3] += ms_since(t);
}

void run_forward(benchmark::State& state, const jp::data::SceneBatch& batch, FusionPath path,
                 double reference_ms) {
  c10::InferenceMode guard;
  model()->set_fusion_path(path);
  for (int warm = 0; warm < 2; ++warm) model()->forward(batch);
  double stage_ms[4] = {0, 0, 0, 0};
  double total_ms = 0;
  for (auto _ : state) {
    const auto start = Clock::now();
    forward_by_stage(batch, stage_ms);
    total_ms += ms_since(start);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["actor_ms"] = stage_ms[0] / n;
  state.counters["lane_ms"] = stage_ms[1] / n;
  state.counters["fusion_ms"] = stage_ms[2] / n;
  state.counters["decoder_ms"] = stage_ms[3] / n;
  state.counters["N"] = static_cast<double>(batch.num_actors[0] + batch.num_lanes[0]);
  if (reference_ms > 0) {
    state.counters["ref_ms"] = reference_ms;
    state.counters["speedup"] = reference_ms / (total_ms / n);
  }
}

// The fused and the reference path alternately, one forward each per iteration, so that both see
// the same machine state (the shared VMs drift by tens of percent within minutes). The reference
// path is the reference's own ATen computation (concatenation, 384-wide projection, K/V
// projections of every pair, MultiheadAttention) without the Python interpreter, so
// path_ratio = reference path / fused is a lower bound of the speed-up over the Python code on
// the machine at hand.
void run_interleaved(benchmark::State& state, const jp::data::SceneBatch& batch,
                     double reference_ms) {
  c10::InferenceMode guard;
  auto& m = model();
  for (auto path : {FusionPath::kReference, FusionPath::kFused}) {
    m->set_fusion_path(path);
    m->forward(batch);
  }
  double fused_ms = 0, path_ms = 0;
  for (auto _ : state) {
    m->set_fusion_path(FusionPath::kReference);
    auto start = Clock::now();
    benchmark::DoNotOptimize(m->forward(batch).trajectories.data_ptr());
    jp::bench::sync();
    path_ms += ms_since(start);
    m->set_fusion_path(FusionPath::kFused);
    start = Clock::now();
    benchmark::DoNotOptimize(m->forward(batch).trajectories.data_ptr());
    jp::bench::sync();
    fused_ms += ms_since(start);
  }
  m->set_fusion_path(FusionPath::kFused);
  const double n = static_cast<double>(state.iterations());
  state.counters["fused_ms"] = fused_ms / n;
  state.counters["refpath_ms"] = path_ms / n;
  state.counters["path_ratio"] = path_ms / fused_ms;
  if (reference_ms > 0) {
    state.counters["ref_ms"] = reference_ms;
    state.counters["speedup"] = reference_ms / (fused_ms / n);
  }
}

// simpl-spec.md §9 Table 1, column 1/1 (median ms; 2-vCPU Xeon SkylakeX, torch 1.13).
const std::map<std::pair<int64_t, int64_t>, double> kReferenceGridMs = {
    {{16, 64}, 96},    {{16, 128}, 315}, {{16, 256}, 1557}, {{32, 64}, 128},   {{32, 128}, 424},
    {{32, 256}, 1667}, {{64, 64}, 226},  {{64, 128}, 601},  {{64, 256}, 2156},
};

// docs/simpl-spec.md §9 Table 3 column (c) forward (median ms, same machine type), by scenario id
// prefix.
const std::map<std::string, double> kReferenceSceneMs = {
    {"08a8b0c9", 69.01}, {"0a0a2bb7", 182.20}, {"0a0af725", 654.53}, {"0a1e6f0a", 189.03},
    {"194e339a", 96.25}, {"24520ce8", 206.01}, {"624a047f", 187.45}, {"7f0ffcc2", 308.47},
};

const char* path_name(FusionPath path) { return jp::models::to_string(path); }

jp::data::SceneBatch& grid_scene(int64_t na, int64_t nl) {
  static std::map<std::pair<int64_t, int64_t>, jp::data::SceneBatch> cache;
  auto it = cache.find({na, nl});
  if (it == cache.end()) it = cache.emplace(std::make_pair(na, nl), random_scene(na, nl)).first;
  return it->second;
}

// ActorNet alone, the channels-last inference kernels and the ATen modules alternately (as in
// run_interleaved): kernels_ms, aten_ms, ratio = aten / kernels, and the kernels' GFLOP/s.
void run_actor_net(benchmark::State& state, int64_t na) {
  c10::InferenceMode guard;
  auto& net = model()->actor_net;
  const auto actors = grid_scene(na, 64).actors;
  for (bool kernels : {false, true}) {
    net->set_inference_kernels(kernels);
    net(actors);
  }
  double kernels_ms = 0, aten_ms = 0;
  for (auto _ : state) {
    net->set_inference_kernels(false);
    auto start = Clock::now();
    benchmark::DoNotOptimize(net(actors).data_ptr());
    jp::bench::sync();
    aten_ms += ms_since(start);
    net->set_inference_kernels(true);
    start = Clock::now();
    benchmark::DoNotOptimize(net(actors).data_ptr());
    jp::bench::sync();
    kernels_ms += ms_since(start);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["kernels_ms"] = kernels_ms / n;
  state.counters["aten_ms"] = aten_ms / n;
  state.counters["ratio"] = aten_ms / kernels_ms;
  // 20.5 MFLOP per actor at the reference widths (history 48, FPN widths 32..256, hidden 128).
  state.counters["kernels_gflops"] = 20.5e6 * static_cast<double>(na) / (kernels_ms / n) / 1e6;
}

void register_grid() {
  for (int64_t na : {1, 16, 32, 64}) {
    const std::string name = "BM_ActorNetKernelsVsAten/" + std::to_string(na);
    benchmark::RegisterBenchmark(name.c_str(),
                                 [na](benchmark::State& state) { run_actor_net(state, na); })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  for (int64_t na : {16, 32, 64}) {
    for (int64_t nl : {64, 128, 256}) {
      const std::string name =
          "BM_SimplForwardVsReferencePath/" + std::to_string(na) + "/" + std::to_string(nl);
      const double ref = kReferenceGridMs.at({na, nl});
      benchmark::RegisterBenchmark(name.c_str(),
                                   [na, nl, ref](benchmark::State& state) {
                                     run_interleaved(state, grid_scene(na, nl), ref);
                                   })
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    }
  }
  for (auto path : {FusionPath::kFused, FusionPath::kFactorized, FusionPath::kReference}) {
    for (int64_t na : {16, 32, 64}) {
      for (int64_t nl : {64, 128, 256}) {
        const std::string name = std::string("BM_SimplForward/") + path_name(path) + "/" +
                                 std::to_string(na) + "/" + std::to_string(nl);
        const double ref = kReferenceGridMs.at({na, nl});
        benchmark::RegisterBenchmark(name.c_str(),
                                     [na, nl, path, ref](benchmark::State& state) {
                                       run_forward(state, grid_scene(na, nl), path, ref);
                                     })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
      }
    }
  }
}

// B copies of the grid scene as one batch (distinct scenes of the same size cost the same).
jp::data::SceneBatch batch_of(int64_t b, int64_t na, int64_t nl) {
  const jp::data::SceneBatch& one = grid_scene(na, nl);
  jp::data::SceneBatch out;
  std::vector<torch::Tensor> actors(static_cast<size_t>(b), one.actors);
  std::vector<torch::Tensor> lanes(static_cast<size_t>(b), one.lanes);
  out.actors = torch::cat(actors);
  out.lanes = torch::cat(lanes);
  for (int64_t i = 0; i < b; ++i) {
    out.rpe.push_back(one.rpe[0].clone());
    out.num_actors.push_back(na);
    out.num_lanes.push_back(nl);
  }
  return out;
}

void register_batches() {
  for (int64_t b : {1, 16}) {
    for (auto [na, nl] : {std::pair<int64_t, int64_t>{16, 64}, {32, 128}, {64, 256}}) {
      const std::string name = "BM_SimplForwardBatch/" + std::to_string(b) + "/" +
                               std::to_string(na) + "/" + std::to_string(nl);
      benchmark::RegisterBenchmark(
          name.c_str(),
          [b, na = na, nl = nl](benchmark::State& state) {
            c10::InferenceMode guard;
            const auto batch = batch_of(b, na, nl);
            model()->set_fusion_path(FusionPath::kFused);
            for (int warm = 0; warm < 2; ++warm) model()->forward(batch);
            jp::bench::sync();
            for (auto _ : state) {
              benchmark::DoNotOptimize(model()->forward(batch).trajectories.data_ptr());
              jp::bench::sync();
            }
            state.counters["ms_per_scene"] = benchmark::Counter(
                static_cast<double>(b) * 1e-3,
                benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
          })
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    }
  }
}

// The fused forward at 1 and 2 threads (jp::models::set_num_threads for the case, then back to 1):
// shows how the inference kernels and at::parallel_for split the work.
void register_threads() {
  for (int threads : {1, 2}) {
    for (auto [na, nl] : {std::pair<int64_t, int64_t>{16, 64}, {64, 64}, {64, 256}}) {
      const std::string name = "BM_SimplForwardThreads/" + std::to_string(threads) + "/" +
                               std::to_string(na) + "/" + std::to_string(nl);
      benchmark::RegisterBenchmark(name.c_str(),
                                   [threads, na = na, nl = nl](benchmark::State& state) {
                                     jp::models::set_num_threads(threads);
                                     const auto ref = kReferenceGridMs.find({na, nl});
                                     run_forward(state, grid_scene(na, nl), FusionPath::kFused,
                                                 ref != kReferenceGridMs.end() ? ref->second : 0);
                                     jp::models::set_num_threads(1);
                                   })
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    }
  }
}

// The fused forward with the packed kernels of each ISA this CPU has (prepare_inference(isa)):
// what a CPU without AVX-512 would run, on this one.
void register_isas() {
  using jp::models::kernels::KernelIsa;
  for (KernelIsa isa :
       {KernelIsa::kAvx512Bf16, KernelIsa::kAvx512, KernelIsa::kAvx2, KernelIsa::kGeneric}) {
    if (!jp::models::kernels::isa_supported(isa)) continue;
    // 12 / 189: the shape of the largest shared real scene (0a0af725), which sets the p99 of
    // bench_latency.
    for (auto [na, nl] : {std::pair<int64_t, int64_t>{16, 64}, {64, 64}, {12, 189}}) {
      const std::string name = std::string("BM_SimplForwardIsa/") +
                               jp::models::kernels::isa_name(isa) + "/" + std::to_string(na) + "/" +
                               std::to_string(nl);
      benchmark::RegisterBenchmark(name.c_str(),
                                   [isa, na = na, nl = nl](benchmark::State& state) {
                                     model()->prepare_inference(isa);
                                     const auto ref = kReferenceGridMs.find({na, nl});
                                     run_forward(state, grid_scene(na, nl), FusionPath::kFused,
                                                 ref != kReferenceGridMs.end() ? ref->second : 0);
                                     model()->prepare_inference();
                                   })
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    }
  }
}

void register_scenes() {
  const auto dir = shared_dir() / "golden" / "scenes";
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return;
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() == ".pt") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  for (const auto& file : files) {
    auto root = jp::serialize::read_torch_archive(file);
    if (!root) continue;
    const auto* actors = (*root)->find("ACTORS");
    const auto* lanes = (*root)->find("LANES");
    const auto* rpe = (*root)->find("RPE");
    if (actors == nullptr || lanes == nullptr || rpe == nullptr) continue;
    jp::data::SceneBatch batch;
    batch.actors = jp::serialize::to_tensor(*actors).contiguous();
    batch.lanes = jp::serialize::to_tensor(*lanes).contiguous();
    batch.rpe = {jp::serialize::to_tensor(*rpe).contiguous()};
    batch.num_actors = {batch.actors.size(0)};
    batch.num_lanes = {batch.lanes.size(0)};
    batch = batch.to(jp::bench::device());
    const std::string id = file.stem().string().substr(0, 8);
    const auto ref = kReferenceSceneMs.find(id);
    const double ref_ms = ref == kReferenceSceneMs.end() ? 0.0 : ref->second;
    const std::string vs_name = "BM_SimplForwardVsReferencePath/scene/" + id;
    benchmark::RegisterBenchmark(
        vs_name.c_str(),
        [batch, ref_ms](benchmark::State& state) { run_interleaved(state, batch, ref_ms); })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    for (auto path : {FusionPath::kFused, FusionPath::kReference}) {
      const std::string name = std::string("BM_SimplForwardScene/") + path_name(path) + "/" + id;
      benchmark::RegisterBenchmark(name.c_str(),
                                   [batch, path, ref_ms](benchmark::State& state) {
                                     run_forward(state, batch, path, ref_ms);
                                   })
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  jp::bench::take_device_flag(&argc, argv);
  jp::models::set_num_threads(1);
  (void)model();  // built outside InferenceMode, as the predictor builds its model
  register_grid();
  register_batches();
  register_threads();
  register_isas();
  register_scenes();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
