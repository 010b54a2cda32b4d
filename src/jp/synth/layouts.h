// The road layouts of the synthetic data set. Each builder returns a finalised layout (conflict
// zones, crosswalk crossings, routing tables computed) in its own layout frame.
#pragma once

#include "jp/synth/rng.h"
#include "jp/synth/road_layout.h"

namespace jp::synth {

// A 4-way intersection (num_arms = 4) or a T-junction (num_arms = 3): randomly sized roads,
// left-turn pockets, bike lanes, parking, crosswalks; all-way stop, two-way stop or signals.
RoadLayout build_junction_layout(int num_arms, Rng& rng);
// An on-ramp joining the right lane of a divided multi-lane road.
RoadLayout build_merge_layout(Rng& rng);
// A multi-lane straight (or gently curved) road with optional bus/bike lanes, parking, a
// mid-block crosswalk and a vehicle blocking a lane.
RoadLayout build_straight_layout(Rng& rng);

RoadLayout build_layout(LayoutKind kind, Rng& rng);

// Computes lane curvatures, predecessors, conflict zones, crosswalk crossings, entry lanes,
// exit groups and routing tables (lane_graph.cpp).
void finalize_layout(RoadLayout& layout);

}  // namespace jp::synth
