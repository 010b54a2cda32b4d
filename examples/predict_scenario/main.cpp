// predict_scenario CHECKPOINT SCENARIO_DIR [OUT.json]: one AV2 scenario folder predicted through
// jointpred's library API (jp::Predictor), the worlds printed, and with OUT.json written in the
// format of `jointpred predict --out` (the install test compares the two files).
#include <cstdio>
#include <filesystem>

#include "jp/av2/dataset.h"
#include "jp/eval/forecast_json.h"
#include "jp/predict/session.h"

int main(int argc, char** argv) {
  if (argc < 3 || argc > 4) {
    std::fprintf(stderr, "usage: %s CHECKPOINT SCENARIO_DIR [OUT.json]\n", argv[0]);
    return 2;
  }
  auto index = jp::av2::discover_dataset(argv[2]);
  if (!index) {
    std::fprintf(stderr, "%s\n", index.error().c_str());
    return 1;
  }
  auto loaded = jp::av2::load_scenario(index->scenarios.front());
  if (!loaded) {
    std::fprintf(stderr, "%s\n", loaded.error().c_str());
    return 1;
  }
  auto predictor = jp::Predictor::open(argv[1]);  // CPU, 1 thread
  if (!predictor) {
    std::fprintf(stderr, "%s\n", predictor.error().c_str());
    return 1;
  }
  jp::WorldsOptions options;  // the model's own worlds, K = 6
  options.with_gt = false;    // as `jointpred predict` without --with-gt
  auto worlds = predictor->predict(loaded->scenario, loaded->map, options);
  if (!worlds) {
    std::fprintf(stderr, "%s\n", worlds.error().c_str());
    return 1;
  }
  std::printf("%s: %s, %d worlds of %d scored actors\n", worlds->scenario_id.c_str(),
              predictor->description().c_str(), worlds->num_worlds, worlds->num_actors());
  for (int k = 0; k < worlds->num_worlds; ++k) {
    const auto focal = worlds->trajectory(k, 0);
    std::printf("  world %d: p = %.4f, focal %s ends at (%.2f, %.2f)\n", k + 1, worlds->probs[k],
                worlds->track_ids.front().c_str(), focal[focal.size() - 2], focal.back());
  }
  if (argc == 4) {
    if (jp::Status status = jp::eval::write_forecasts_json(argv[3], std::span(&*worlds, 1)); !status) {
      std::fprintf(stderr, "%s\n", status.message().c_str());
      return 1;
    }
  }
  return 0;
}
