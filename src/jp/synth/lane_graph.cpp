// Lane-graph analysis of a built layout: curvature, conflict zones between lanes, crosswalk
// crossings, entries, exits and routing tables.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "jp/synth/layouts.h"

namespace jp::synth {

namespace {

// Largest half width of the users of a lane type (car 1.0 incl. mirrors, bus 1.3, bike 0.4).
double user_half_width(av2::LaneType type) {
  switch (type) {
    case av2::LaneType::kBike: return 0.4;
    case av2::LaneType::kBus: return 1.3;
    default: return 1.0;
  }
}

bool contains(const std::vector<int>& list, int value) {
  return std::find(list.begin(), list.end(), value) != list.end();
}

bool share_any(const std::vector<int>& a, const std::vector<int>& b) {
  for (int x : a) {
    if (contains(b, x)) return true;
  }
  return false;
}

void compute_curvatures(RoadLayout& layout) {
  for (SimLane& lane : layout.lanes) {
    const int n = static_cast<int>(lane.heading_L.size());
    const int k = std::max(1, static_cast<int>(std::lround(1.0 / lane.ds)));
    double max_kappa = 0.0;
    for (int i = 0; i < n; ++i) {
      const int a = std::max(0, i - k);
      const int b = std::min(n - 1, i + k);
      if (b == a) continue;
      const double kappa =
          std::abs(angle_diff(lane.heading_L[b], lane.heading_L[a])) / ((b - a) * lane.ds);
      max_kappa = std::max(max_kappa, kappa);
    }
    lane.max_curvature = max_kappa;
  }
}

struct Sample {
  int64_t cell = 0;
  int lane = 0;
  int index = 0;
  Vec2 p;
};

constexpr double kCell = 3.0;

int64_t cell_key(int64_t ix, int64_t iy) { return (ix + (1 << 20)) * (int64_t{1} << 22) + (iy + (1 << 20)); }

void compute_zones(RoadLayout& layout) {
  const int num_lanes = static_cast<int>(layout.lanes.size());
  // Lanes that can conflict: junction connectors, lanes next to them, and lanes that share a
  // predecessor or successor with another lane (merges, diverges, pockets).
  std::vector<uint8_t> candidate(static_cast<size_t>(num_lanes), 0);
  for (int l = 0; l < num_lanes; ++l) {
    const SimLane& lane = layout.lanes[static_cast<size_t>(l)];
    if (lane.is_intersection || lane.successors.size() > 1 || lane.predecessors.size() > 1) {
      candidate[static_cast<size_t>(l)] = 1;
    }
    for (int next : lane.successors) {
      if (lane.successors.size() > 1) candidate[static_cast<size_t>(next)] = 1;
      if (layout.lanes[static_cast<size_t>(next)].is_intersection) candidate[static_cast<size_t>(l)] = 1;
    }
    for (int prev : lane.predecessors) {
      if (lane.predecessors.size() > 1) candidate[static_cast<size_t>(prev)] = 1;
      if (layout.lanes[static_cast<size_t>(prev)].is_intersection) candidate[static_cast<size_t>(l)] = 1;
    }
  }
  std::vector<Sample> samples;
  for (int l = 0; l < num_lanes; ++l) {
    if (!candidate[static_cast<size_t>(l)]) continue;
    const SimLane& lane = layout.lanes[static_cast<size_t>(l)];
    const int n = static_cast<int>(lane.center_L.size());
    for (int i = 0; i < n; i += 2) {
      const Vec2 p = lane.center_L[static_cast<size_t>(i)];
      samples.push_back({cell_key(static_cast<int64_t>(std::floor(p.x / kCell)),
                                  static_cast<int64_t>(std::floor(p.y / kCell))),
                         l, i, p});
      if (i + 2 >= n && i != n - 1) {
        const Vec2 q = lane.center_L.back();
        samples.push_back({cell_key(static_cast<int64_t>(std::floor(q.x / kCell)),
                                    static_cast<int64_t>(std::floor(q.y / kCell))),
                           l, n - 1, q});
      }
    }
  }
  std::sort(samples.begin(), samples.end(), [](const Sample& a, const Sample& b) {
    return a.cell != b.cell ? a.cell < b.cell : (a.lane != b.lane ? a.lane < b.lane : a.index < b.index);
  });
  // Pair spans: [minA, maxA, minB, maxB] in sample indices, -1 when no hit.
  struct Span {
    int a0 = std::numeric_limits<int>::max();
    int a1 = -1;
    int b0 = std::numeric_limits<int>::max();
    int b1 = -1;
  };
  std::vector<Span> spans(static_cast<size_t>(num_lanes) * static_cast<size_t>(num_lanes));
  std::vector<uint8_t> excluded(spans.size(), 0);
  for (int a = 0; a < num_lanes; ++a) {
    for (int s : layout.lanes[static_cast<size_t>(a)].successors) {
      excluded[static_cast<size_t>(a) * num_lanes + s] = 1;
      excluded[static_cast<size_t>(s) * num_lanes + a] = 1;
    }
  }
  auto cell_range = [&](int64_t key) {
    auto lo = std::lower_bound(samples.begin(), samples.end(), key,
                               [](const Sample& s, int64_t k) { return s.cell < k; });
    auto hi = lo;
    while (hi != samples.end() && hi->cell == key) ++hi;
    return std::pair{lo, hi};
  };
  size_t i = 0;
  while (i < samples.size()) {
    size_t j = i;
    while (j < samples.size() && samples[j].cell == samples[i].cell) ++j;
    const int64_t key = samples[i].cell;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        const auto [lo, hi] = cell_range(key + dx * (int64_t{1} << 22) + dy);
        for (size_t a_idx = i; a_idx < j; ++a_idx) {
          const Sample& sa = samples[a_idx];
          const SimLane& lane_a = layout.lanes[static_cast<size_t>(sa.lane)];
          for (auto it = lo; it != hi; ++it) {
            const Sample& sb = *it;
            if (sb.lane <= sa.lane) continue;
            const size_t pair = static_cast<size_t>(sa.lane) * num_lanes + sb.lane;
            if (excluded[pair]) continue;
            const SimLane& lane_b = layout.lanes[static_cast<size_t>(sb.lane)];
            const double threshold =
                user_half_width(lane_a.lane_type) + user_half_width(lane_b.lane_type) + 0.6;
            if (squared_norm(sa.p - sb.p) >= threshold * threshold) continue;
            Span& span = spans[pair];
            span.a0 = std::min(span.a0, sa.index);
            span.a1 = std::max(span.a1, sa.index);
            span.b0 = std::min(span.b0, sb.index);
            span.b1 = std::max(span.b1, sb.index);
          }
        }
      }
    }
    i = j;
  }
  for (int a = 0; a < num_lanes; ++a) {
    for (int b = a + 1; b < num_lanes; ++b) {
      const Span& span = spans[static_cast<size_t>(a) * num_lanes + b];
      if (span.a1 < 0) continue;
      SimLane& lane_a = layout.lanes[static_cast<size_t>(a)];
      SimLane& lane_b = layout.lanes[static_cast<size_t>(b)];
      ConflictZone zone;
      zone.lane = {a, b};
      zone.begin = {std::max(0.0, (span.a0 - 1) * lane_a.ds), std::max(0.0, (span.b0 - 1) * lane_b.ds)};
      zone.end = {std::min(lane_a.length, (span.a1 + 1) * lane_a.ds),
                  std::min(lane_b.length, (span.b1 + 1) * lane_b.ds)};
      const bool reach_end = zone.end[0] >= lane_a.length - 1.5 && zone.end[1] >= lane_b.length - 1.5;
      const bool from_start = zone.begin[0] <= 1.5 && zone.begin[1] <= 1.5;
      if (share_any(lane_a.successors, lane_b.successors) && reach_end) {
        zone.kind = ZoneKind::kMerge;
        zone.end = {lane_a.length, lane_b.length};
      } else if (share_any(lane_a.predecessors, lane_b.predecessors) && from_start) {
        zone.kind = ZoneKind::kDiverge;
        zone.begin = {0.0, 0.0};
        // Turning vehicles swing their rear out: keep the order a little beyond the core.
        zone.end = {std::min(lane_a.length, zone.end[0] + 5.0), std::min(lane_b.length, zone.end[1] + 5.0)};
      } else {
        zone.kind = ZoneKind::kCrossing;
      }
      const int index = static_cast<int>(layout.zones.size());
      layout.zones.push_back(zone);
      lane_a.zones.push_back(index);
      lane_b.zones.push_back(index);
    }
  }
}

void compute_crossings(RoadLayout& layout) {
  for (int c = 0; c < static_cast<int>(layout.crosswalks.size()); ++c) {
    const Crosswalk& cw = layout.crosswalks[static_cast<size_t>(c)];
    const Vec2 perp = rot90(cw.axis_dir);
    for (int l = 0; l < static_cast<int>(layout.lanes.size()); ++l) {
      SimLane& lane = layout.lanes[static_cast<size_t>(l)];
      int first = -1;
      int last = -1;
      for (int i = 0; i < static_cast<int>(lane.center_L.size()); ++i) {
        const Vec2 d = lane.center_L[static_cast<size_t>(i)] - cw.axis_start_L;
        const double u = dot(d, cw.axis_dir);
        const double v = dot(d, perp);
        if (u >= -0.5 && u <= cw.axis_length + 0.5 && std::abs(v) <= 0.5 * cw.width + 0.3) {
          if (first < 0) first = i;
          last = i;
        }
      }
      if (first < 0) continue;
      LaneCrossing crossing;
      crossing.lane = l;
      crossing.crosswalk = c;
      crossing.s_begin = first * lane.ds;
      crossing.s_end = last * lane.ds;
      const int mid = (first + last) / 2;
      const Vec2 d = lane.center_L[static_cast<size_t>(mid)] - cw.axis_start_L;
      crossing.u_center = dot(d, cw.axis_dir);
      const double sine =
          std::abs(cross(cw.axis_dir, unit_from_angle(lane.heading_L[static_cast<size_t>(mid)])));
      crossing.u_half = lane.half_width[static_cast<size_t>(mid)] / std::max(0.3, sine);
      lane.crossings.push_back(static_cast<int>(layout.crossings.size()));
      layout.crossings.push_back(crossing);
    }
  }
}

void compute_entries_and_exits(RoadLayout& layout) {
  layout.entry_lanes.clear();
  layout.exit_groups.clear();
  for (int l = 0; l < static_cast<int>(layout.lanes.size()); ++l) {
    const SimLane& lane = layout.lanes[static_cast<size_t>(l)];
    // Traffic enters at the map boundary only (not on lanes that merely lack a connector).
    if (lane.predecessors.empty() && !lane.is_intersection &&
        distance(lane.center_L.front(), layout.focus_L) > 45.0) {
      layout.entry_lanes.push_back(l);
    }
    if (!lane.successors.empty()) continue;
    bool placed = false;
    for (ExitGroup& group : layout.exit_groups) {
      const SimLane& other = layout.lanes[static_cast<size_t>(group.lanes.front())];
      if (std::abs(angle_diff(other.heading_L.back(), lane.heading_L.back())) < 0.35 &&
          distance(other.center_L.back(), lane.center_L.back()) < 40.0) {
        group.lanes.push_back(l);
        placed = true;
        break;
      }
    }
    if (!placed) layout.exit_groups.push_back(ExitGroup{{l}});
  }
}

void compute_route_costs(RoadLayout& layout) {
  const size_t n = layout.lanes.size();
  const size_t groups = layout.exit_groups.size();
  constexpr float kInf = std::numeric_limits<float>::infinity();
  layout.route_cost.assign(kNumRoutedClasses * groups * n, kInf);
  for (int c = 0; c < kNumRoutedClasses; ++c) {
    const auto agent_class = static_cast<AgentClass>(c);
    for (size_t g = 0; g < groups; ++g) {
      float* cost = layout.route_cost.data() + (c * groups + g) * n;
      for (int l : layout.exit_groups[g].lanes) {
        const SimLane& lane = layout.lanes[static_cast<size_t>(l)];
        if (class_may_use(agent_class, lane.lane_type)) cost[l] = static_cast<float>(lane.length);
      }
      for (size_t iteration = 0; iteration < n; ++iteration) {
        bool changed = false;
        for (size_t l = n; l-- > 0;) {
          const SimLane& lane = layout.lanes[l];
          if (!class_may_use(agent_class, lane.lane_type)) continue;
          float best = cost[l];
          for (int s : lane.successors) {
            if (std::isfinite(cost[s])) best = std::min(best, cost[s] + static_cast<float>(lane.length));
          }
          if (agent_class != AgentClass::kBike && lane.allow_lane_change && !lane.is_intersection) {
            for (int neighbor : {lane.left_same, lane.right_same}) {
              if (neighbor < 0) continue;
              if (!class_may_use(agent_class, layout.lanes[static_cast<size_t>(neighbor)].lane_type)) {
                continue;
              }
              if (std::isfinite(cost[neighbor])) {
                best = std::min(best, cost[neighbor] + RoadLayout::kLaneChangeCost);
              }
            }
          }
          if (best < cost[l]) {
            cost[l] = best;
            changed = true;
          }
        }
        if (!changed) break;
      }
    }
  }
}

}  // namespace

void finalize_layout(RoadLayout& layout) {
  compute_curvatures(layout);
  compute_zones(layout);
  compute_crossings(layout);
  compute_entries_and_exits(layout);
  compute_route_costs(layout);
  layout.max_speed_limit = 0.0;
  for (const SimLane& lane : layout.lanes) {
    layout.max_speed_limit = std::max(layout.max_speed_limit, lane.speed_limit);
  }
}

}  // namespace jp::synth
