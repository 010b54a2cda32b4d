// SIMPL track selection and ordering (simpl-spec.md §1.2): buckets focal, AV, scored,
// unscored, fragments in file order, and the three drop rules.
#pragma once

#include <vector>

#include "jp/av2/scenario.h"
#include "jp/core/status.h"
#include "jp/scene/scene_options.h"
#include "jp/scene/simpl_scene.h"

namespace jp::scene {

struct ActorSelection {
  std::vector<const av2::Track*> tracks;  // kept tracks, actor order
  std::vector<ActorBucket> buckets;       // [tracks.size()]
  std::vector<DroppedTrack> dropped;      // file order
};

// Centerline points of the whole map for the far-from-map test, with per-segment bounding boxes
// so that the test touches only segments within reach.
class MapPointIndex {
 public:
  // points_xy_W: [S * points_per_segment, 2] city frame (the av2 centerlines, xy).
  MapPointIndex(std::vector<double> points_xy_W, int points_per_segment, double radius_m);
  // True when some map point is within radius_m (Euclidean, as the reference's
  // `np.min(np.linalg.norm(...)) > radius` is false) of some of the given points.
  bool any_within(const double* points_xy_W, int num_points) const;

 private:
  std::vector<double> points_xy_W_;
  std::vector<double> boxes_;  // [S, 4] min_x, min_y, max_x, max_y, grown by radius (+ slack)
  int points_per_segment_;
  double radius_m_;
  double radius_sq_slack_;  // radius^2 with a relative slack; exact sqrt test below it
};

// `num_steps` = T of the scene (states at timesteps >= T are ignored). Errors: no focal track
// (id == focal_track_id and category FOCAL_TRACK), no "AV" track.
Expected<ActorSelection> select_actors(const av2::Scenario& scenario,
                                       const MapPointIndex& map_points, const SceneOptions& options,
                                       int num_steps);

}  // namespace jp::scene
