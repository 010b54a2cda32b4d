// Conversion of a RoadLayout into an AV2 static map in the city frame.
#pragma once

#include "jp/av2/static_map.h"
#include "jp/synth/road_layout.h"

namespace jp::synth {

// Lanes in id order with 3-D boundaries (z from the layout's ground plane), mark and lane
// types, graph edges and neighbours by id, and a 2-D JSON centre line (<= 2 m spacing, end
// points at the boundary-end midpoints); drivable areas and pedestrian crossings. Coordinates
// are rounded to 1 cm like the AV2 files.
av2::StaticMap to_static_map(const RoadLayout& layout);

}  // namespace jp::synth
