// Pedestrians: sidewalk walks and crosswalk crossings. Pedestrians step onto a crosswalk only
// when no vehicle is on it or unable to stop; vehicles then yield until they have passed.
#include <algorithm>
#include <cmath>

#include "jp/synth/traffic_sim.h"
#include "jp/synth/traffic_sim_internal.h"

namespace jp::synth {

namespace {
constexpr double kDt = kSimStepS;
Vec2 right_normal(Vec2 d) { return {d.y, -d.x}; }
}  // namespace

void TrafficSimulator::pedestrian_pose(const Agent& ped, double s, Vec2* point,
                                       Vec2* direction) const {
  const auto& pts = ped.ped_points;
  const auto& cum = ped.ped_cum;
  size_t i = 1;
  while (i + 1 < pts.size() && cum[i] < s) ++i;
  const double seg = cum[i] - cum[i - 1];
  const double t = seg > 0.0 ? std::clamp((s - cum[i - 1]) / seg, 0.0, 1.0) : 0.0;
  *point = lerp(pts[i - 1], pts[i], t);
  *direction = seg > 0.0 ? (1.0 / seg) * (pts[i] - pts[i - 1]) : Vec2{1.0, 0.0};
}

void TrafficSimulator::spawn_pedestrian(int path_index, double s, bool initial) {
  const PedPath& path = layout_.ped_paths[static_cast<size_t>(path_index)];
  const auto& pts = path.points_L;
  if (pts.size() < 2) return;
  // Keep-right offsets of at least 0.45 m: people walking in opposite directions pass
  // each other with >= 0.9 m between their centres.
  // Offsets stay below 0.75 m so that parallel walkways 2.2 m apart never touch.
  double offset = rng_.uniform(0.45, 0.75);
  if (path.crosswalk >= 0) {
    const double half = 0.5 * layout_.crosswalks[static_cast<size_t>(path.crosswalk)].width;
    offset = rng_.uniform(0.45, std::max(0.5, std::min(0.75, half - 0.4)));
  }
  // Keep right: offset every vertex along the miter of the adjacent right normals.
  std::vector<Vec2> shifted(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec2 d_in = i > 0 ? pts[i] - pts[i - 1] : pts[1] - pts[0];
    const Vec2 d_out = i + 1 < pts.size() ? pts[i + 1] - pts[i] : d_in;
    const Vec2 n_in = right_normal((1.0 / norm(d_in)) * d_in);
    const Vec2 n_out = right_normal((1.0 / norm(d_out)) * d_out);
    Vec2 m = n_in + n_out;
    const double len = norm(m);
    m = len > 1e-6 ? (1.0 / len) * m : n_out;
    shifted[i] = pts[i] + (offset / std::max(0.4, dot(m, n_out))) * m;
  }
  // Round the corners (radius up to 1.2 m) so that walking directions change smoothly;
  // remember the arc length of every original vertex.
  std::vector<Vec2> smooth;
  std::vector<double> vertex_s(pts.size(), 0.0);
  smooth.push_back(shifted.front());
  double length = 0.0;
  auto push = [&](Vec2 q) {
    length += distance(smooth.back(), q);
    smooth.push_back(q);
  };
  for (size_t i = 1; i + 1 < shifted.size(); ++i) {
    const Vec2 d_in = shifted[i] - shifted[i - 1];
    const Vec2 d_out = shifted[i + 1] - shifted[i];
    const double l_in = norm(d_in);
    const double l_out = norm(d_out);
    const double turn = std::abs(angle_diff(std::atan2(d_out.y, d_out.x), std::atan2(d_in.y, d_in.x)));
    if (turn < 0.05 || l_in < 1e-6 || l_out < 1e-6) {
      push(shifted[i]);
      vertex_s[i] = length;
      continue;
    }
    const double r = std::min({1.2, 0.45 * l_in, 0.45 * l_out});
    const Vec2 a = shifted[i] - (r / l_in) * d_in;
    const Vec2 b = shifted[i] + (r / l_out) * d_out;
    push(a);
    constexpr int kSteps = 6;
    for (int k = 1; k <= kSteps; ++k) {
      const double t = static_cast<double>(k) / kSteps;
      const Vec2 q = (1 - t) * (1 - t) * a + 2 * (1 - t) * t * shifted[i] + t * t * b;
      push(q);
      if (k == kSteps / 2) vertex_s[i] = length;
    }
  }
  push(shifted.back());
  vertex_s.back() = length;
  shifted = std::move(smooth);
  std::vector<double> cum(shifted.size(), 0.0);
  for (size_t i = 1; i < shifted.size(); ++i) cum[i] = cum[i - 1] + distance(shifted[i - 1], shifted[i]);
  // Walking speed through each turn keeps the lateral acceleration below ~1.2 m/s^2.
  std::vector<double> cap(shifted.size(), 10.0);
  for (size_t i = 1; i + 1 < shifted.size(); ++i) {
    const Vec2 d_in = shifted[i] - shifted[i - 1];
    const Vec2 d_out = shifted[i + 1] - shifted[i];
    const double turn = std::abs(angle_diff(std::atan2(d_out.y, d_out.x), std::atan2(d_in.y, d_in.x)));
    if (turn < 1e-3) continue;
    const double radius = 0.5 * (norm(d_in) + norm(d_out)) / turn;
    cap[i] = std::sqrt(1.2 * radius);
  }
  s = std::clamp(s, 0.0, cum.back() - 0.5);
  double cross_s0 = 0.0;
  double cross_s1 = 0.0;
  double u_dir = 1.0;
  if (path.crosswalk >= 0) {
    cross_s0 = vertex_s[static_cast<size_t>(path.cross_index)];
    cross_s1 = vertex_s[static_cast<size_t>(path.cross_index) + 1];
    const Crosswalk& cw = layout_.crosswalks[static_cast<size_t>(path.crosswalk)];
    u_dir = dot(pts[static_cast<size_t>(path.cross_index) + 1] - pts[static_cast<size_t>(path.cross_index)],
                cw.axis_dir) > 0.0
                ? 1.0
                : -1.0;
    // Never start on the carriageway.
    if (s > cross_s0 - 0.5 && s < cross_s1 + 0.5) s = initial ? cross_s1 + 0.6 : 0.0;
    if (s >= cum.back()) return;
  }
  // Position check before creating the agent.
  Vec2 p;
  {
    size_t i = 1;
    while (i + 1 < shifted.size() && cum[i] < s) ++i;
    const double seg = cum[i] - cum[i - 1];
    p = lerp(shifted[i - 1], shifted[i], seg > 0 ? (s - cum[i - 1]) / seg : 0.0);
  }
  if (!space_free(p, 0.6)) return;
  const int index = new_agent(AgentClass::kPedestrian, av2::ObjectType::kPedestrian);
  Agent& ped = agents_[static_cast<size_t>(index)];
  ped.is_pedestrian = true;
  ped.lane_bound = false;
  ped.ped_points = std::move(shifted);
  ped.ped_cum = std::move(cum);
  ped.ped_speed_cap = std::move(cap);
  ped.ped_s = s;
  ped.ped_v_des = rng_.clamped_normal(1.35, 0.2, 0.8, 1.9);
  ped.v = initial ? ped.ped_v_des : 0.8 * ped.ped_v_des;
  ped.crosswalk = path.crosswalk;
  ped.cross_s0 = cross_s0;
  ped.cross_s1 = cross_s1;
  ped.ped_u_dir = u_dir;
  ped.ped_state = path.crosswalk < 0 ? 3 : (s < cross_s0 ? 0 : 3);
  Vec2 dir;
  pedestrian_pose(ped, ped.ped_s, &ped.p, &dir);
  ped.heading = std::atan2(dir.y, dir.x);
  ped.vel = ped.v * dir;
}

bool TrafficSimulator::crosswalk_clear_for(const Agent& ped) const {
  const Crosswalk& cw = layout_.crosswalks[static_cast<size_t>(ped.crosswalk)];
  if (cw.signal_group >= 0 && layout_.signal.active) {
    if (layout_.signal.light(cw.signal_group, time_s_) != SignalPlan::Light::kRed) return false;
    const double crossing_time = (ped.cross_s1 - ped.cross_s0) / std::max(0.8, ped.ped_v_des);
    if (layout_.signal.time_until_green(cw.signal_group, time_s_) < crossing_time + 2.0) return false;
  }
  for (int c : crosswalk_crossings_[static_cast<size_t>(ped.crosswalk)]) {
    const LaneCrossing& crossing = layout_.crossings[static_cast<size_t>(c)];
    for (const Registration& reg : registry_[static_cast<size_t>(crossing.lane)]) {
      const Agent& vehicle = agents_[static_cast<size_t>(reg.agent)];
      const double front = reg.s + 0.5 * vehicle.length;
      const double rear = reg.s - 0.5 * vehicle.length;
      if (rear < crossing.s_end + 0.8 && front > crossing.s_begin - 0.8) return false;
      if (front <= crossing.s_begin - 0.8) {
        const double dist = crossing.s_begin - front;
        const double b = vehicle.is_static ? 3.0 : vehicle.params.comfort_decel;
        const double needed = vehicle.v * vehicle.v / (2.0 * b) + 1.5 + 1.2 * vehicle.v;
        if (dist < needed) return false;
      }
    }
  }
  return true;
}

void TrafficSimulator::crosswalk_constraint(int agent_index, Constraint* c) {
  const Agent& agent = agents_[static_cast<size_t>(agent_index)];
  const DriverParams& p = agent.params;
  const double front = agent.front();
  const double v = agent.v;
  const SimLane& cur = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(agent.route_pos)])];
  double v0 = cur.speed_limit * p.speed_factor;
  if (p.desired_speed > 0.0) v0 = std::min(v0, p.desired_speed);
  for (int k = agent.route_pos; k < agent.route_len; ++k) {
    const double start = agent.route_start[static_cast<size_t>(k)];
    if (start - front > 45.0) break;
    const SimLane& lane = layout_.lanes[static_cast<size_t>(agent.route[static_cast<size_t>(k)])];
    for (int ci : lane.crossings) {
      const LaneCrossing& crossing = layout_.crossings[static_cast<size_t>(ci)];
      const double c0 = start + crossing.s_begin;
      const double c1 = start + crossing.s_end;
      if (front > c0 + 0.3) continue;
      const double target = c0 - 1.0;
      const double gap = std::max(0.06, target - front);
      // Keep the crosswalk clear: do not enter it without room behind a standing leader.
      const double leader_rear = front + leader_gap_;
      if (leader_rear < c1 + agent.length + 1.0 && leader_v_ < 1.5) {
        c->take(idm_follow(p, v, v0, gap, 0.0), -1, false, InteractionKind::kYield);
      }
      const Crosswalk& cw = layout_.crosswalks[static_cast<size_t>(crossing.crosswalk)];
      for (int ped_index : crosswalk_peds_[static_cast<size_t>(crossing.crosswalk)]) {
        const Agent& ped = agents_[static_cast<size_t>(ped_index)];
        const double u = dot(ped.p - cw.axis_start_L, cw.axis_dir);
        const double lo = crossing.u_center - crossing.u_half - 1.2;
        const double hi = crossing.u_center + crossing.u_half + 1.2;
        const bool passed = ped.ped_u_dir > 0 ? u > hi : u < lo;
        if (passed) continue;
        const double dist_to = ped.ped_u_dir > 0 ? lo - u : u - hi;
        if (dist_to > 0.0) {
          const double t_ped = dist_to / std::max(ped.v, 0.8);
          const double t_pass = (c1 + agent.length + 0.5 - front) / std::max(v, 0.5);
          if (t_ped > t_pass + 1.5) continue;
        }
        c->take(idm_follow(p, v, v0, gap, 0.0), ped_index, true, InteractionKind::kPedestrianYield);
      }
    }
  }
}

void TrafficSimulator::step_pedestrians() {
  const int n = static_cast<int>(agents_.size());
  for (int i = 0; i < n; ++i) {
    Agent& ped = agents_[static_cast<size_t>(i)];
    if (!ped.active || !ped.is_pedestrian || ped.is_static) continue;
    double target = ped.ped_v_des;
    if (ped.crosswalk >= 0 && ped.ped_state <= 1) {
      const double dist = ped.cross_s0 - ped.ped_s;
      if (dist < 2.0) {
        const bool clear = crosswalk_clear_for(ped);
        if (clear && (ped.ped_state == 1 || dist < 0.6)) {
          ped.ped_state = 2;
        } else if (!clear) {
          ped.ped_state = 1;
        }
        if (ped.ped_state == 1) target = std::min(target, std::sqrt(1.6 * std::max(0.0, dist - 0.05)));
      }
    }
    if (ped.crosswalk >= 0 && ped.ped_state == 2 && ped.ped_s >= ped.cross_s1) ped.ped_state = 3;
    {
      // Slow down for turns within the next two metres.
      const auto& cum = ped.ped_cum;
      size_t j = 0;
      while (j + 1 < cum.size() && cum[j + 1] < ped.ped_s) ++j;
      for (; j < cum.size() && cum[j] < ped.ped_s + 2.0; ++j) {
        const double ahead = std::max(0.0, cum[j] - ped.ped_s);
        target = std::min(target, std::sqrt(ped.ped_speed_cap[j] * ped.ped_speed_cap[j] + 2.0 * 1.5 * ahead));
      }
    }
    const Vec2 dir_i = unit_from_angle(ped.heading);
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      const Agent& other = agents_[static_cast<size_t>(j)];
      if (!other.active || !other.is_pedestrian) continue;
      const Vec2 d = other.p - ped.p;
      const double dist2 = squared_norm(d);
      if (dist2 > 16.0) continue;
      const Vec2 rel_v = other.vel - target * dir_i;
      const double rv2 = squared_norm(rel_v);
      const double t = rv2 > 1e-6 ? std::clamp(-dot(d, rel_v) / rv2, 0.0, 3.0) : 0.0;
      const double d_min = norm(d + t * rel_v);
      if (d_min >= 0.75) continue;
      // Yield to whoever is in front; when both are in front of each other the lower index
      // goes first (standing people never have to give way).
      const bool other_ahead = dot(dir_i, d) > 0.1;
      const bool self_ahead = dot(unit_from_angle(other.heading), -1.0 * d) > 0.1;
      if (other_ahead && (other.is_static || !self_ahead || i > j)) {
        target = std::min(target, std::max(0.0, (std::sqrt(dist2) - 0.9) / 1.5));
      }
    }
    const double dv = std::clamp(target - ped.v, -2.0 * kDt, 1.0 * kDt);
    ped.v = std::max(0.0, ped.v + dv);
    double s = ped.ped_s + ped.v * kDt;
    if (ped.ped_state == 1 && s >= ped.cross_s0) s = ped.cross_s0;
    ped.ped_s = s;
    if (ped.ped_s >= ped.ped_cum.back()) {
      ped.active = false;
      continue;
    }
    Vec2 dir;
    pedestrian_pose(ped, ped.ped_s, &ped.p, &dir);
    const double want = std::atan2(dir.y, dir.x);
    ped.heading = wrap_angle(ped.heading + std::clamp(angle_diff(want, ped.heading), -0.35, 0.35));
    ped.vel = ped.v * dir;
  }
}

}  // namespace jp::synth
