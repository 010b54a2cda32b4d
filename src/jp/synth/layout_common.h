// Helpers shared by the layout builders: city placement, sidewalks, crosswalks, parking,
// street furniture and drivable-area polygons.
#pragma once

#include <span>
#include <vector>

#include "jp/synth/lane_builder.h"
#include "jp/synth/rng.h"
#include "jp/synth/road_layout.h"

namespace jp::synth {

// City-like placement: rotation, offsets of hundreds to thousands of metres, z 10-30 m with a
// gentle slope.
CityTransform sample_city_transform(Rng& rng);

// Random paint for a road edge, a two-way divider and a lane separator.
av2::LaneMarkType sample_edge_mark(Rng& rng);
av2::LaneMarkType sample_divider_mark(Rng& rng, bool single_lane_each_way);

// Closed ring around a lane's centre line, `half_width` each side (first vertex not repeated).
std::vector<Vec2> strip_polygon(const SimLane& lane, double half_width);
// Ring of the band [t0, t1] x [lat_lo, lat_hi] of a reference line (curved lines sampled ~4 m).
std::vector<Vec2> band_polygon(const RefLine& ref, double t0, double t1, double lat_lo,
                               double lat_hi);

// A crosswalk across the band [lat_lo, lat_hi] of `ref` between stations t and t + width.
// Returns its index in layout.crosswalks.
int add_crosswalk(LaneBuilder& builder, const RefLine& ref, double t, double width, double lat_lo,
                  double lat_hi, int signal_group);

// Pedestrian routes crossing crosswalk `crosswalk` (both directions): along the sidewalk at
// `sidewalk_offset` beyond each curb, `approach_len` metres toward increasing (or decreasing,
// when approach_sign < 0) station, to the curb, across, and away on the far sidewalk.
void add_crossing_paths(RoadLayout& layout, const RefLine& ref, int crosswalk, double t_mid,
                        double lat_lo, double lat_hi, double sidewalk_offset, double approach_len,
                        double approach_sign);
// Sidewalk-only walks (both directions) on the line `lateral` between stations t0 and t1.
void add_sidewalk_walks(RoadLayout& layout, const RefLine& ref, double t0, double t1,
                        double lateral);
// Parking spots on the line `lateral`, stations t0..t1, cars facing `heading_offset` relative to
// the reference heading (0 or pi).
void add_parking_spots(RoadLayout& layout, Rng& rng, const RefLine& ref, double t0, double t1,
                       double lateral, double heading_offset);
// Street-furniture spots (static objects, parked bicycles) on the line `lateral`.
void add_furniture_spots(RoadLayout& layout, Rng& rng, const RefLine& ref, double t0, double t1,
                         double lateral);

}  // namespace jp::synth
