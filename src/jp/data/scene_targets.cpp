#include "jp/data/scene_targets.h"

namespace jp::data {

namespace {
torch::Tensor to_device(const torch::Tensor& t, const torch::Device& device) {
  return t.defined() ? t.to(device, /*non_blocking=*/device.is_cuda()) : t;
}
}  // namespace

SceneTargets SceneTargets::to(const torch::Device& device) const {
  SceneTargets out = *this;
  out.pos_fut = to_device(pos_fut, device);
  out.ang_fut = to_device(ang_fut, device);
  out.vel_fut = to_device(vel_fut, device);
  out.has_fut = to_device(has_fut, device);
  out.train_mask = to_device(train_mask, device);
  out.yaw_loss_mask = to_device(yaw_loss_mask, device);
  out.actor_ctrs = to_device(actor_ctrs, device);
  out.actor_vecs = to_device(actor_vecs, device);
  out.orig = to_device(orig, device);
  out.rot = to_device(rot, device);
  return out;
}

}  // namespace jp::data
