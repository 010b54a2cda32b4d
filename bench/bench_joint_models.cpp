// Inference time of the paper models (Table II's shape, not its GPU numbers), 1 thread, eval
// mode, torch::InferenceMode, paper widths (D = 128, K = 6; four SFT layers for (1)-(4), 2 + 2
// at inference for the CVAE), random inputs (the time does not depend on the weights).
//
// BM_PaperModel/<model>/<N_a>/<N_l>: forward of one scene plus the world assembly of the model:
//   (1) recombination of all N_a actors' marginal modes (beam search, K = 6), (2)-(4) the scene
//   modes as they are, (5/6) K = 6 prior samples decoded as one batch. Counter assembly_ms.
// BM_PaperModelFit/<model>: the same over the grid N_a in {8, 16, 32, 64} x N_l in {32, 64, 128,
//   256} (median of 3 per point) and the paper's fit T = g0 + ga N_a + gl N_l: counters g0_ms,
//   ga_ms, gl_ms, r2, mean_ms.
// BM_PaperModelTrain/<model>/<path>/<N_a>/<N_l>: one training step of the model (train mode,
//   dropout on, its training loss: SIMPL's for (1), the scene-level loss for (2)-(4), the ELBO on
//   the posterior's one decoded copy for the CVAE; backward; Adam) with the SFT layers on path 1
//   (factorized ATen maths) or 2 (fused, the trainer's default); random targets.
// BM_CvaeDecoderLayer/<shared>/<N_a>/<N_l>: the CVAE decoder's first SFT layer for its K = 6
//   copies of one scene (paper widths, seeded weights, random tokens and edge, copies differing
//   in their actor rows only), CPU only, as CvaeModelImpl::run_stack runs it:
//   share_across_copies, then per copy the restore of the actor edge rows and the fused layer.
//   shared 0: only the memory GEMM E W_e^T is shared (from = N, the code before session 21);
//   1: also the lane receivers' attention over the lane senders (from = N_a).
// --device cuda[:N] (bench_device.h): models and inputs there, the device synchronised before
// each clock reading.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "bench_device.h"
#include "jp/eval/timing_fit.h"
#include "jp/joint/recombination.h"
#include "jp/losses/training_loss.h"
#include "jp/models/layers/packed_linear.h"
#include "jp/models/layers/sft_layer.h"
#include "jp/models/model_factory.h"
#include "jp/models/threads.h"
#include "jp/train/adam_step.h"
#include "random_targets.h"

namespace {

using Clock = std::chrono::steady_clock;

const char* const kModels[] = {"marginal_recombination", "joint_loss", "multi_mlp",
                               "anchor_transformer", "cvae"};

std::shared_ptr<jp::models::MotionModelImpl>& model(int index) {
  static std::vector<std::shared_ptr<jp::models::MotionModelImpl>> models = [] {
    std::vector<std::shared_ptr<jp::models::MotionModelImpl>> out;
    for (int i = 0; i < 5; ++i) {
      jp::models::ModelConfig spec;  // paper widths
      if (i == 2) spec.decoder = jp::models::DecoderKind::kMultiMlp;
      if (i == 3) spec.decoder = jp::models::DecoderKind::kAnchorTransformer;
      if (i == 4) spec.kind = jp::models::ModelKind::kCvae;
      torch::manual_seed(0);
      auto m = jp::models::make_model(spec);
      m->to(jp::bench::device());
      m->prepare_inference();
      out.push_back(m);
    }
    return out;
  }();
  return models[static_cast<size_t>(index)];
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

// One inference: forward + world assembly; returns (total ms, assembly ms).
std::pair<double, double> infer(int index, const jp::data::SceneBatch& batch) {
  c10::InferenceMode guard;
  jp::bench::sync();
  const auto t0 = Clock::now();
  const auto out = model(index)->forward(batch);
  jp::bench::sync();
  const auto t1 = Clock::now();
  if (index == 0) {
    // Recombination over every actor of the scene (the paper's post-processing).
    const auto probs = out.probs.to(torch::kCPU, torch::kFloat64).contiguous();  // host copy
    const auto* p = probs.data_ptr<double>();
    const auto modes = jp::joint::top_k_joint_modes(
        std::span<const double>(p, static_cast<size_t>(probs.numel())),
        static_cast<int>(probs.size(0)), static_cast<int>(probs.size(1)), 6);
    benchmark::DoNotOptimize(modes.data());
  }
  benchmark::DoNotOptimize(out.trajectories.data_ptr());
  const auto t2 = Clock::now();
  return {std::chrono::duration<double, std::milli>(t2 - t0).count(),
          std::chrono::duration<double, std::milli>(t2 - t1).count()};
}

void BM_PaperModel(benchmark::State& state) {
  jp::models::set_num_threads(1);
  const int index = static_cast<int>(state.range(0));
  const auto batch = random_scene(state.range(1), state.range(2));
  infer(index, batch);  // warm-up
  double assembly = 0;
  for (auto _ : state) assembly += infer(index, batch).second;
  state.SetLabel(kModels[index]);
  state.counters["assembly_ms"] = assembly / static_cast<double>(state.iterations());
}

void BM_PaperModelFit(benchmark::State& state) {
  jp::models::set_num_threads(1);
  const int index = static_cast<int>(state.range(0));
  jp::eval::TimingFit fit;
  for (auto _ : state) {
    std::vector<jp::eval::TimingSample> samples;
    for (const int64_t na : {8, 16, 32, 64}) {
      for (const int64_t nl : {32, 64, 128, 256}) {
        const auto batch = random_scene(na, nl);
        infer(index, batch);
        std::vector<double> ms;
        for (int r = 0; r < 3; ++r) ms.push_back(infer(index, batch).first);
        std::sort(ms.begin(), ms.end());
        samples.push_back({static_cast<double>(na), static_cast<double>(nl), ms[1]});
      }
    }
    auto fitted = jp::eval::fit_timing(samples);
    if (!fitted) {
      state.SkipWithError(fitted.error().c_str());
      return;
    }
    fit = *fitted;
  }
  state.SetLabel(kModels[index]);
  state.counters["g0_ms"] = fit.g0;
  state.counters["ga_ms"] = fit.ga;
  state.counters["gl_ms"] = fit.gl;
  state.counters["r2"] = fit.r2;
  state.counters["mean_ms"] = fit.mean_ms;
}

jp::data::SceneTargets random_targets(int64_t na) {
  torch::manual_seed(na);
  return jp::bench::random_targets(na);
}

void BM_PaperModelTrain(benchmark::State& state) {
  jp::models::set_num_threads(1);
  const int index = static_cast<int>(state.range(0));
  const auto path =
      state.range(1) == 1 ? jp::models::FusionPath::kFactorized : jp::models::FusionPath::kFused;
  jp::models::ModelConfig spec;
  spec.fusion_path = path;
  if (index == 2) spec.decoder = jp::models::DecoderKind::kMultiMlp;
  if (index == 3) spec.decoder = jp::models::DecoderKind::kAnchorTransformer;
  if (index == 4) spec.kind = jp::models::ModelKind::kCvae;
  torch::manual_seed(0);
  auto m = jp::models::make_model(spec);
  m->train();
  m->to(jp::bench::device());
  torch::optim::Adam adam(m->parameters(), torch::optim::AdamOptions(1e-3));
  jp::losses::LossConfig loss;
  loss.kind = index == 0   ? jp::losses::LossKind::kSimpl
              : index == 4 ? jp::losses::LossKind::kElbo
                           : jp::losses::LossKind::kScene;
  const auto batch = random_scene(state.range(2), state.range(3));
  const auto targets = random_targets(state.range(2));
  jp::models::ForwardOptions forward;
  forward.targets = &targets;
  for (auto _ : state) {
    const auto out = m->forward(batch, forward);
    const auto terms = jp::losses::training_loss(out, targets, loss);
    adam.zero_grad();
    terms.loss.backward();
    jp::train::adam_step(adam);
    benchmark::DoNotOptimize(terms.loss.item<float>());
    jp::bench::sync();
  }
  state.SetLabel(std::string(kModels[index]) + " " + jp::models::to_string(path));
}

void BM_CvaeDecoderLayer(benchmark::State& state) {
  jp::models::set_num_threads(1);
  const bool share_lanes = state.range(0) == 1;
  const int64_t na = state.range(1), n = na + state.range(2), copies = 6;
  torch::manual_seed(0);
  jp::models::SftLayer layer(jp::models::SftLayerOptions(128, 128).d_ffn(256).n_head(8));
  jp::models::prepare_inference(*layer);
  c10::InferenceMode guard;
  const auto edge = torch::randn({n, n, 128});
  auto node = torch::randn({copies, n, 128});
  node.narrow(1, na, n - na).copy_(node[0].narrow(0, na, n - na).expand({copies, -1, -1}));
  jp::models::SftRows rows;
  rows.edge_receivers = na;  // the first of two decoder layers (CvaeModelImpl::run_stack)
  auto buffer = edge.clone();
  for (auto _ : state) {
    const auto shared = layer->share_across_copies(node[0], edge, rows, share_lanes ? na : n);
    for (int64_t c = 0; c < copies; ++c) {
      buffer.narrow(0, 0, na).copy_(edge.narrow(0, 0, na));
      const auto out = layer->forward_fused_inplace(node[c], buffer, rows, 0, nullptr, &shared);
      benchmark::DoNotOptimize(out.data_ptr());
    }
  }
  state.SetLabel(share_lanes ? "edge GEMM + lane attention shared" : "edge GEMM shared");
}

void train_grid(benchmark::internal::Benchmark* b) {
  for (int64_t m = 0; m < 5; ++m) {
    for (const int64_t path : {1, 2}) b->Args({m, path, 16, 64});
  }
}

void grid(benchmark::internal::Benchmark* b) {
  for (int64_t m = 0; m < 5; ++m) {
    for (const auto& [na, nl] :
         std::vector<std::pair<int64_t, int64_t>>{{16, 64}, {32, 128}, {64, 256}, {12, 189}}) {
      b->Args({m, na, nl});
    }
  }
}

}  // namespace

BENCHMARK(BM_PaperModel)->Apply(grid)->Unit(benchmark::kMillisecond)->MinTime(0.5);
BENCHMARK(BM_PaperModelTrain)->Apply(train_grid)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CvaeDecoderLayer)
    ->ArgsProduct({{0, 1}, {12}, {189}})
    ->ArgsProduct({{0, 1}, {16, 32, 64}, {64}})
    ->Args({0, 32, 128})
    ->Args({1, 32, 128})
    ->Args({0, 64, 256})
    ->Args({1, 64, 256})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PaperModelFit)->DenseRange(0, 4)->Unit(benchmark::kMillisecond)->Iterations(1);

int main(int argc, char** argv) { return jp::bench::run_benchmarks(argc, argv); }
