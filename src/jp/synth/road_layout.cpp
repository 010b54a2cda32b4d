#include "jp/synth/road_layout.h"

#include <algorithm>
#include <cmath>

namespace jp::synth {

std::string_view to_string(LayoutKind kind) {
  switch (kind) {
    case LayoutKind::kIntersection: return "intersection";
    case LayoutKind::kTJunction: return "t_junction";
    case LayoutKind::kMerge: return "merge";
    case LayoutKind::kStraight: return "straight";
  }
  return "unknown";
}

std::optional<LayoutKind> parse_layout_kind(std::string_view text) {
  for (int k = 0; k < kNumLayoutKinds; ++k) {
    const auto kind = static_cast<LayoutKind>(k);
    if (text == to_string(kind)) return kind;
  }
  return std::nullopt;
}

bool class_may_use(AgentClass agent_class, av2::LaneType lane_type) {
  switch (agent_class) {
    case AgentClass::kCar: return lane_type == av2::LaneType::kVehicle;
    case AgentClass::kBus: return lane_type != av2::LaneType::kBike;
    case AgentClass::kBike: return lane_type != av2::LaneType::kBus;
    default: return false;
  }
}

void SimLane::pose_at(double s, double lateral, Vec2* point, double* heading) const {
  const size_t n = center_L.size();
  double h = 0.0;
  Vec2 p;
  if (s <= 0.0) {
    h = heading_L.front();
    p = center_L.front() + s * unit_from_angle(h);
  } else if (s >= length) {
    h = heading_L.back();
    p = center_L.back() + (s - length) * unit_from_angle(h);
  } else {
    const double x = s / ds;
    size_t i = static_cast<size_t>(x);
    if (i > n - 2) i = n - 2;
    const double t = x - static_cast<double>(i);
    p = lerp(center_L[i], center_L[i + 1], t);
    h = heading_L[i] + t * angle_diff(heading_L[i + 1], heading_L[i]);
  }
  if (lateral != 0.0) p = p + lateral * Vec2{-std::sin(h), std::cos(h)};
  *point = p;
  *heading = h;
}

double SimLane::heading_at(double s) const {
  if (s <= 0.0) return heading_L.front();
  if (s >= length) return heading_L.back();
  const double x = s / ds;
  size_t i = std::min(static_cast<size_t>(x), center_L.size() - 2);
  const double t = x - static_cast<double>(i);
  return heading_L[i] + t * angle_diff(heading_L[i + 1], heading_L[i]);
}

SignalPlan::Light SignalPlan::light(int group, double time_s) const {
  if (!active || group < 0) return Light::kGreen;
  const double cycle = cycle_s();
  double t = std::fmod(time_s + offset_s, cycle);
  if (t < 0) t += cycle;
  const double start = group == 0 ? 0.0 : green_s[0] + yellow_s + all_red_s;
  const double rel = t - start;
  if (rel >= 0 && rel < green_s[group]) return Light::kGreen;
  if (rel >= green_s[group] && rel < green_s[group] + yellow_s) return Light::kYellow;
  return Light::kRed;
}

double SignalPlan::time_until_green(int group, double time_s) const {
  if (!active || group < 0) return 0.0;
  const double cycle = cycle_s();
  double t = std::fmod(time_s + offset_s, cycle);
  if (t < 0) t += cycle;
  const double start = group == 0 ? 0.0 : green_s[0] + yellow_s + all_red_s;
  double rel = t - start;
  if (rel < 0) rel += cycle;
  if (rel < green_s[group]) return 0.0;
  return cycle - rel;
}

double SignalPlan::green_left(int group, double time_s) const {
  if (!active || group < 0) return 1e9;
  const double cycle = cycle_s();
  double t = std::fmod(time_s + offset_s, cycle);
  if (t < 0) t += cycle;
  const double start = group == 0 ? 0.0 : green_s[0] + yellow_s + all_red_s;
  double rel = t - start;
  if (rel < 0) rel += cycle;
  return rel < green_s[group] ? green_s[group] - rel : 0.0;
}

}  // namespace jp::synth
