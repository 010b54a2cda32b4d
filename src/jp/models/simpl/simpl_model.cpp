#include "jp/models/simpl/simpl_model.h"

#include <numeric>

#include "jp/core/check.h"
#include "jp/models/decoders/mlp_decoder.h"
#include "jp/models/precision.h"

namespace jp::models {

namespace {

std::shared_ptr<TrajectoryDecoderImpl> make_mlp_decoder(const SimplOptions& options) {
  return std::make_shared<MlpDecoderImpl>(MlpDecoderOptions()
                                              .d_embed(options.d_embed())
                                              .num_modes(options.num_modes())
                                              .pred_steps(options.pred_steps())
                                              .bezier_order(options.bezier_order())
                                              .step_dt_s(options.step_dt_s()));
}

}  // namespace

SimplModelImpl::SimplModelImpl(const SimplOptions& options)
    : SimplModelImpl(options, make_mlp_decoder(options)) {}

SimplModelImpl::SimplModelImpl(const SimplOptions& options,
                               std::shared_ptr<TrajectoryDecoderImpl> decoder)
    : options_(options) {
  options.validate();
  JP_CHECK(decoder != nullptr, "SimplModel: decoder is null");
  actor_net = register_module("actor_net", ActorNet(ActorNetOptions()
                                                        .in_channels(options.actor_channels())
                                                        .hidden_size(options.d_actor())
                                                        .n_fpn_scale(options.n_fpn_scale())));
  lane_net = register_module("lane_net", LaneNet(LaneNetOptions()
                                                     .in_channels(options.lane_channels())
                                                     .hidden_size(options.d_lane())));
  fusion_net = register_module("fusion_net", FusionNet(options));
  pred_net = register_module("pred_net", std::move(decoder));
  set_fusion_path(options.fusion_path());
}

void SimplModelImpl::set_fusion_path(FusionPath path) {
  fusion_net->set_path(path);
  actor_net->set_inference_kernels(path == FusionPath::kFused);
}

void check_scene_batch(const data::SceneBatch& batch, const SimplOptions& options, const char* who) {
  const size_t scenes = batch.num_actors.size();
  JP_CHECK(scenes >= 1, who, ": empty batch");
  JP_CHECK(batch.num_lanes.size() == scenes && batch.rpe.size() == scenes, who,
           ": num_actors, num_lanes and rpe must have one entry per scene");
  JP_CHECK(batch.actors.dim() == 3 && batch.actors.size(1) == options.actor_channels() &&
               batch.actors.size(2) == options.actor_steps(),
           who, ": actors must be [sum N_a, ", options.actor_channels(), ", ",
           options.actor_steps(), "], got ", batch.actors.sizes());
  JP_CHECK(batch.lanes.dim() == 3 && batch.lanes.size(1) == options.lane_nodes() &&
               batch.lanes.size(2) == options.lane_channels(),
           who, ": lanes must be [sum N_l, ", options.lane_nodes(), ", ",
           options.lane_channels(), "], got ", batch.lanes.sizes());
  const int64_t total_actors =
      std::accumulate(batch.num_actors.begin(), batch.num_actors.end(), int64_t{0});
  const int64_t total_lanes =
      std::accumulate(batch.num_lanes.begin(), batch.num_lanes.end(), int64_t{0});
  JP_CHECK(total_actors == batch.actors.size(0) && total_lanes == batch.lanes.size(0), who,
           ": num_actors/num_lanes sum to ", total_actors, "/", total_lanes,
           " but the batch has ", batch.actors.size(0), "/", batch.lanes.size(0), " rows");
}

EncoderOutput SimplModelImpl::encode(const data::SceneBatch& batch, bool need_lanes) {
  check_scene_batch(batch, options_, "SimplModel");
  const bool lanes_needed = need_lanes || pred_net->needs_lane_tokens();
  auto actors = actor_net(batch.actors);
  auto lanes = lane_net(batch.lanes);
  auto fused =
      fusion_net(actors, lanes, batch.rpe, batch.num_actors, batch.num_lanes, lanes_needed);
  EncoderOutput out;
  out.actors = fused.actors;
  out.lanes = fused.lanes;
  out.num_actors = batch.num_actors;
  out.num_lanes = batch.num_lanes;
  return out;
}

ModelOutput SimplModelImpl::forward(const data::SceneBatch& batch, const ForwardOptions&) {
  EncoderOutput encoded = encode(batch);
  // The trajectory head in fp32 under bf16 autocast (precision.h says why).
  const AutocastSuspend fp32_head(encoded.actors.device());
  encoded.actors = fp32_input(encoded.actors);
  encoded.lanes = fp32_input(encoded.lanes);
  return pred_net->forward(encoded);
}

}  // namespace jp::models
