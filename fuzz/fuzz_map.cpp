// libFuzzer target for the static map parser: any input must give an error or a map whose
// centerlines and polygons compute without crashing, and valid maps must survive a round trip
// through the writer unchanged.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "jp/av2/static_map.h"
#include "jp/av2/static_map_writer.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto map = jp::av2::StaticMap::parse(text, "fuzz");
  if (!map.has_value()) return 0;
  for (size_t i = 0; i < map->lane_segments().size(); ++i) {
    (void)map->centerline(i);
    (void)map->lane_polygon(i);
    (void)jp::av2::make_json_centerline(map->lane_segments()[i]);
  }
  for (size_t i = 0; i < map->drivable_areas().size(); ++i) (void)map->drivable_area_polygon(i);
  for (size_t i = 0; i < map->pedestrian_crossings().size(); ++i) (void)map->crossing_polygon(i);
  // The writer must reproduce every parsed map (json centerline z is written as 0 by design).
  jp::av2::StaticMap flat = *map;
  for (auto& lane : flat.lane_segments_) {
    for (auto& p : lane.json_centerline_W) p.z = 0.0;
  }
  auto again = jp::av2::StaticMap::parse(jp::av2::static_map_to_json(flat), "fuzz round trip");
  if (!again.has_value() || !(*again == flat)) std::abort();
  return 0;
}
