// The project's configurations (configs/**/*.yaml), embedded in the binary at build time
// (cmake/EmbedConfigs.cmake): `experiment` without --configs, `train --config paper/joint_loss`
// and `experiment --configs study` work from any folder, from a build tree or an installed binary.
//
// resolve_config(name) reads a file when `name` is an existing path; otherwise it looks the name
// up among the embedded configurations, with or without a leading "configs/" and the ".yaml"
// suffix ("configs/paper/multi_mlp.yaml", "paper/multi_mlp" and "paper/multi_mlp.yaml" are the
// same). An unknown name is an error that lists what is embedded.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "jp/core/status.h"

namespace jp::train {

struct EmbeddedConfig {
  const char* name;  // path under configs/, e.g. "paper/multi_mlp.yaml"
  const char* text;  // the file's contents at build time
};

const std::vector<EmbeddedConfig>& embedded_configs();

struct ConfigSource {
  std::string name;  // the file path, or "configs/<name> (embedded)"
  std::string text;
};

Expected<ConfigSource> resolve_config(std::string_view name);

// The embedded configurations in folder `folder` (e.g. "paper"): their names without folder and
// suffix ("multi_mlp").
std::vector<std::string> embedded_config_names(std::string_view folder);

}  // namespace jp::train
