#include "jp/models/cvae/cvae_model.h"

#include <torch/torch.h>

#include <algorithm>

#include "jp/core/check.h"
#include "jp/models/layers/mlp.h"
#include "jp/models/parallel.h"
#include "jp/models/precision.h"
#include "jp/models/simpl/simpl_model.h"

namespace jp::models {

namespace {

// The largest FPN depth (<= 4, like SIMPL's) whose halvings divide the future length.
int64_t fpn_scales_for(int64_t steps) {
  int64_t scales = 4;
  while (scales > 1 && steps % (int64_t{1} << (scales - 1)) != 0) --scales;
  return scales;
}

SimplOptions stack_options(const CvaeOptions& o) {
  SimplOptions s = o.simpl();
  s.n_scene_layer(o.sft_layers());
  return s;
}

}  // namespace

void CvaeOptions::validate() const {
  simpl().validate();
  JP_CHECK(latent_dim() >= 1, "CvaeOptions: latent_dim must be >= 1, got ", latent_dim());
  JP_CHECK(sft_layers() >= 1, "CvaeOptions: sft_layers must be >= 1, got ", sft_layers());
  JP_CHECK(min_log_var() < max_log_var(), "CvaeOptions: min_log_var must be < max_log_var");
}

torch::Tensor gaussian_kl(const LatentGaussian& q, const LatentGaussian& p) {
  // KL(N(mq, vq) || N(mp, vp)) = 1/2 sum_d [log vp - log vq + (vq + (mq - mp)^2) / vp - 1].
  auto term =
      p.log_var - q.log_var + (q.log_var.exp() + (q.mean - p.mean).pow(2)) / p.log_var.exp() - 1.0;
  return 0.5 * term.sum(-1);
}

torch::Tensor future_features(const torch::Tensor& pos_fut, const torch::Tensor& has_fut) {
  JP_CHECK(pos_fut.dim() == 3 && pos_fut.size(2) == 2 && has_fut.dim() == 2 &&
               has_fut.size(0) == pos_fut.size(0) && has_fut.size(1) == pos_fut.size(1),
           "future_features: pos_fut [M, T, 2] and has_fut [M, T] expected, got ", pos_fut.sizes(),
           " and ", has_fut.sizes());
  auto valid = has_fut.to(pos_fut.scalar_type()).unsqueeze(-1);  // [M, T, 1]
  auto pos = pos_fut * valid;
  // Previous position and validity; before the first step: the origin, valid.
  auto prev =
      torch::cat({torch::zeros_like(pos.narrow(1, 0, 1)), pos.narrow(1, 0, pos.size(1) - 1)}, 1);
  auto prev_valid = torch::cat(
      {torch::ones_like(valid.narrow(1, 0, 1)), valid.narrow(1, 0, valid.size(1) - 1)}, 1);
  auto disp = (pos - prev) * valid * prev_valid;
  return torch::cat({pos, disp, valid}, -1).permute({0, 2, 1}).contiguous();  // [M, 5, T]
}

CvaeModelImpl::CvaeModelImpl(const CvaeOptions& options) : options_(options) {
  options.validate();
  const auto& s = options.simpl();
  const int64_t d = s.d_embed();
  actor_net = register_module("actor_net", ActorNet(ActorNetOptions()
                                                        .in_channels(s.actor_channels())
                                                        .hidden_size(s.d_actor())
                                                        .n_fpn_scale(s.n_fpn_scale())));
  lane_net = register_module(
      "lane_net", LaneNet(LaneNetOptions().in_channels(s.lane_channels()).hidden_size(s.d_lane())));
  future_net =
      register_module("future_net", ActorNet(ActorNetOptions()
                                                 .in_channels(kFutureChannels)
                                                 .hidden_size(d)
                                                 .n_fpn_scale(fpn_scales_for(s.pred_steps()))));
  proj_actor = register_module("proj_actor", make_mlp({s.d_actor(), d}));
  proj_lane = register_module("proj_lane", make_mlp({s.d_lane(), d}));
  proj_rpe = register_module("proj_rpe", make_mlp({s.rpe_channels(), s.d_rpe()}));
  const auto stack = stack_options(options);
  const int64_t db = options.latent_dim();
  post_proj = register_module("post_proj", make_mlp({2 * d, d}));
  post_sft = register_module("post_sft", SymmetricFusionTransformer(stack));
  post_head = register_module("post_head", make_mlp({d, d}, 2 * db));
  prior_sft = register_module("prior_sft", SymmetricFusionTransformer(stack));
  prior_head = register_module("prior_head", make_mlp({d, d}, 2 * db));
  dec_proj = register_module("dec_proj", make_mlp({d + db, d}));
  dec_sft = register_module("dec_sft", SymmetricFusionTransformer(stack));
  pred_net = register_module("pred_net", MlpDecoder(MlpDecoderOptions()
                                                        .d_embed(d)
                                                        .num_modes(1)
                                                        .pred_steps(s.pred_steps())
                                                        .bezier_order(s.bezier_order())
                                                        .step_dt_s(s.step_dt_s())));
  set_fusion_path(s.fusion_path());
}

void CvaeModelImpl::set_fusion_path(FusionPath path) {
  fusion_path_ = path;
  actor_net->set_inference_kernels(path == FusionPath::kFused);
  future_net->set_inference_kernels(path == FusionPath::kFused);
}

CvaeModelImpl::Encoded CvaeModelImpl::encode(const data::SceneBatch& batch) {
  const auto& s = options_.simpl();
  check_scene_batch(batch, s, "CvaeModel");
  const size_t scenes = batch.num_actors.size();
  Encoded enc;
  enc.actors = mlp_forward(proj_actor, actor_net(batch.actors));
  enc.lanes = mlp_forward(proj_lane, lane_net(batch.lanes));
  for (size_t b = 0; b < scenes; ++b) {
    const int64_t n = batch.num_actors[b] + batch.num_lanes[b];
    JP_CHECK(batch.num_actors[b] >= 1, "CvaeModel: scene ", b, " has no actors");
    JP_CHECK(batch.rpe[b].dim() == 3 && batch.rpe[b].size(0) == s.rpe_channels() &&
                 batch.rpe[b].size(1) == n && batch.rpe[b].size(2) == n,
             "CvaeModel: rpe of scene ", b, " must be [", s.rpe_channels(), ", ", n, ", ", n,
             "], got ", batch.rpe[b].sizes());
    // Receiver-major E[j, i] from rpe[:, i, j], as FusionNet::embed_rpe.
    enc.edge.push_back(embed_rpe_receiver_major(proj_rpe, batch.rpe[b], fusion_path_).unsqueeze(0));
  }
  return enc;
}

torch::Tensor CvaeModelImpl::run_stack(SymmetricFusionTransformer& stack,
                                       const torch::Tensor& actor_tokens, const Encoded& enc,
                                       const data::SceneBatch& batch) {
  // actor_tokens: [C, sum N_a, D] (C copies) -> [C, sum N_a, D].
  const int64_t copies = actor_tokens.size(0);
  const int64_t layers = stack->num_layers();
  std::vector<torch::Tensor> out;
  int64_t actor_offset = 0, lane_offset = 0;
  for (size_t b = 0; b < batch.num_actors.size(); ++b) {
    const int64_t na = batch.num_actors[b];
    const int64_t nl = batch.num_lanes[b];
    auto lanes = enc.lanes.narrow(0, lane_offset, nl).unsqueeze(0).expand({copies, nl, -1});
    auto x = torch::cat({actor_tokens.narrow(1, actor_offset, na), lanes}, 1);  // [C, N, D]
    // Only the actor rows leave the stack: the last layer computes actor receivers and no edges
    // (nothing reads the edge after the stack), the one before it updates the edges of actor
    // receivers only (exact).
    auto rows_for = [&](int64_t idx) {
      SftRows rows;
      if (idx == layers - 1) {
        rows.receivers = na;
        rows.edge_receivers = 0;
      }
      if (idx == layers - 2) rows.edge_receivers = na;
      return rows;
    };
    const auto shared_edge = enc.edge[b].select(0, 0);  // [N, N, D_e]
    if (fusion_path_ == FusionPath::kFused && stack->fused_applicable(x, shared_edge)) {
      // CPU inference: the copies go through the fused kernels one after another, each with the
      // shared edge copied into one reused buffer that its layers update in place, so the
      // working set stays [N, N, D_e] instead of [C, N, N, D_e] intermediates.
      // The first layer of every copy sees the same edge and the same lane tokens, so its
      // memory GEMM E W_e^T (N^2 D_e D) and the lane receivers' attention over the lane senders
      // are computed once for all copies (SftLayerImpl::share_across_copies; the same maths,
      // summed in another order).
      torch::NoGradGuard no_grad;
      CopyShared shared;
      if (copies > 1) {
        shared = stack->layer(0)->share_across_copies(x.select(0, 0), shared_edge, rows_for(0), na);
      }
      // Edge rows the layers overwrite in place: only those are restored between copies.
      int64_t dirty = 0;
      for (int64_t idx = 0; idx < layers; ++idx) {
        if (!stack->layer(idx)->options().update_edge()) continue;
        const SftRows rows = rows_for(idx);
        const int64_t receivers = rows.receivers < 0 ? x.size(1) : rows.receivers;
        dirty = std::max(dirty, rows.edge_receivers < 0 ? receivers : rows.edge_receivers);
      }
      // With several threads the copies themselves are shared out (parallel_dynamic), each
      // thread with its own edge buffer, and each copy runs whole on one thread (its kernels see
      // the parallel region and stay on it): the copies are independent, so this scales where
      // splitting each copy's small layers would not, and every copy's numbers are those of one
      // thread.
      std::vector<torch::Tensor> copies_out(static_cast<size_t>(copies));
      parallel_dynamic(copies, [&](WorkQueue& queue) {
        torch::Tensor buffer;  // allocated at this thread's first copy
        for (int64_t c; queue.take(c);) {
          if (!buffer.defined()) {
            buffer = torch::empty_like(shared_edge, torch::MemoryFormat::Contiguous);
            buffer.copy_(shared_edge);
          } else if (dirty > 0) {
            buffer.narrow(0, 0, dirty).copy_(shared_edge.narrow(0, 0, dirty));
          }
          auto xc = x.select(0, c).contiguous();
          for (int64_t idx = 0; idx < layers; ++idx) {
            xc = stack->layer(idx)->forward_fused_inplace(
                xc, buffer, rows_for(idx), options_.simpl().fusion_tile_rows(), nullptr,
                idx == 0 && copies > 1 ? &shared : nullptr);
          }
          copies_out[static_cast<size_t>(c)] = xc;  // [N_a, D]
        }
      });
      out.push_back(torch::stack(copies_out));  // [C, N_a, D]
    } else if (fusion_path_ == FusionPath::kFused &&
               stack->layer(0)->fused_train_applicable(x.select(0, 0), shared_edge)) {
      // Training on the CPU: each copy through the fused training path (one copy during
      // training, the posterior's), all reading the shared edge; autograd adds their gradients.
      std::vector<torch::Tensor> copies_out;
      for (int64_t c = 0; c < copies; ++c) {
        auto xc = x.select(0, c);
        auto edge = shared_edge;
        for (int64_t idx = 0; idx < layers; ++idx) {
          auto layer_out = stack->layer(idx)->forward_fused_train(xc, edge, rows_for(idx));
          xc = layer_out.node;
          edge = layer_out.edge;
        }
        copies_out.push_back(xc);  // [N_a, D]
      }
      out.push_back(torch::stack(copies_out));  // [C, N_a, D]
    } else {
      auto edge = enc.edge[b];
      for (int64_t idx = 0; idx < layers; ++idx) {
        auto layer_out = stack->layer(idx)->forward_factorized(x, edge, rows_for(idx));
        x = layer_out.node;
        edge = layer_out.edge;
      }
      out.push_back(x);  // [C, N_a, D]
    }
    actor_offset += na;
    lane_offset += nl;
  }
  return out.size() == 1 ? out[0] : torch::cat(out, 1);
}

LatentGaussian CvaeModelImpl::head_gaussian(torch::nn::Sequential& head,
                                            const torch::Tensor& tokens) {
  auto params = mlp_forward(head, tokens);  // [..., 2 D_B]
  LatentGaussian g;
  const int64_t db = options_.latent_dim();
  g.mean = params.narrow(-1, 0, db);
  g.log_var = params.narrow(-1, db, db).clamp(options_.min_log_var(), options_.max_log_var());
  return g;
}

LatentGaussian CvaeModelImpl::prior(const data::SceneBatch& batch) {
  const auto enc = encode(batch);
  return head_gaussian(prior_head,
                       run_stack(prior_sft, enc.actors.unsqueeze(0), enc, batch).squeeze(0));
}

ModelOutput CvaeModelImpl::decode(const torch::Tensor& latents, const Encoded& enc,
                                  const data::SceneBatch& batch) {
  const int64_t copies = latents.size(0);
  auto actors = enc.actors.unsqueeze(0).expand({copies, -1, -1});
  auto tokens = mlp_forward(dec_proj, torch::cat({actors, latents}, -1));  // [C, sum N_a, D]
  auto fused = run_stack(dec_sft, tokens, enc, batch);
  // The trajectory head in fp32 under bf16 autocast (precision.h says why).
  const AutocastSuspend fp32_head(fused.device());
  return pred_net->decode(fp32_input(fused).reshape({-1, fused.size(-1)}));  // [C * sum N_a], K = 1
}

torch::Tensor cvae_world_probabilities(int64_t k) {
  JP_CHECK(k >= 1, "cvae_world_probabilities: K must be >= 1");
  const double uniform = 1.0 / static_cast<double>(k);
  const double delta = 1e-4 / static_cast<double>(k);
  auto p = torch::empty({k}, torch::kFloat64);
  for (int64_t i = 0; i < k; ++i) {
    p[i] = uniform + delta * (0.5 * static_cast<double>(k - 1) - static_cast<double>(i));
  }
  return p.to(torch::kFloat32);
}

ModelOutput CvaeModelImpl::forward(const data::SceneBatch& batch, const ForwardOptions& options) {
  const auto enc = encode(batch);
  const int64_t total = enc.actors.size(0);
  const int64_t scenes = static_cast<int64_t>(batch.num_actors.size());
  const auto pr = head_gaussian(
      prior_head, run_stack(prior_sft, enc.actors.unsqueeze(0), enc, batch).squeeze(0));
  ModelOutput out;
  out.num_actors = batch.num_actors;
  if (options.targets != nullptr) {
    const auto& t = *options.targets;
    JP_CHECK(t.pos_fut.defined() && t.pos_fut.size(0) == total &&
                 t.pos_fut.size(1) == options_.simpl().pred_steps(),
             "CvaeModel: targets must hold [", total, ", ", options_.simpl().pred_steps(),
             ", 2] futures, got ", t.pos_fut.sizes());
    auto z_gt = future_net(future_features(t.pos_fut, t.has_fut));
    auto post_tokens = mlp_forward(post_proj, torch::cat({z_gt, enc.actors}, -1));
    const auto post = head_gaussian(
        post_head, run_stack(post_sft, post_tokens.unsqueeze(0), enc, batch).squeeze(0));
    // Reparameterised sample b = mu + sigma * eps (gradients reach mu_q and sigma_q).
    auto b = post.mean + (0.5 * post.log_var).exp() * torch::randn_like(post.mean);
    auto decoded = decode(b.unsqueeze(0), enc, batch);
    out.trajectories = decoded.trajectories;  // [M, 1, T, 2]
    out.velocities = decoded.velocities;
    out.control_points = decoded.control_points;
    out.probs = torch::ones({total, 1}, enc.actors.options());
    out.kl = gaussian_kl(post, pr);
    out.scene_logits = torch::zeros({scenes, 1}, enc.actors.options());
    out.scene_probs = torch::ones({scenes, 1}, enc.actors.options());
    return out;
  }
  const int64_t k = options.num_samples > 0 ? options.num_samples : num_modes();
  const bool mean_first = options.mean_first.value_or(options_.mean_first());
  auto eps = torch::randn({k, total, options_.latent_dim()}, enc.actors.options());
  if (mean_first) eps.select(0, 0).zero_();
  auto latents = pr.mean.unsqueeze(0) + (0.5 * pr.log_var).exp().unsqueeze(0) * eps;
  auto decoded = decode(latents, enc, batch);  // rows copy-major: c * M + m
  const int64_t steps = decoded.trajectories.size(2);
  const int64_t points = decoded.control_points.size(2);
  auto to_modes = [&](const torch::Tensor& t, int64_t len) {
    return t.view({k, total, len, 2}).permute({1, 0, 2, 3}).contiguous();  // [M, K, len, 2]
  };
  out.trajectories = to_modes(decoded.trajectories, steps);
  out.velocities = to_modes(decoded.velocities, steps);
  out.control_points = to_modes(decoded.control_points, points);
  // Samples of the prior are equally likely draws, but equal probabilities let a reader's unstable
  // sort (av2's submission loader sorts worlds by probability) permute the worlds differently per
  // actor. So world k gets 1/K + delta ((K - 1) / 2 - k), delta = 1e-4 / K: strictly decreasing
  // (world 1, the prior mean when mean_first, is the most probable), summing to 1, within 1e-4 of
  // uniform.
  out.scene_probs =
      cvae_world_probabilities(k).to(enc.actors.options()).unsqueeze(0).repeat({scenes, 1});
  out.scene_logits = out.scene_probs.log();
  out.probs = out.scene_probs.narrow(0, 0, 1).expand({total, k}).contiguous();
  return out;
}

}  // namespace jp::models
