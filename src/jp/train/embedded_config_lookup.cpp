#include <filesystem>

#include "jp/core/file_util.h"
#include "jp/train/embedded_configs.h"

namespace jp::train {

namespace {

std::string normalised(std::string_view name) {
  std::string key(name);
  if (key.rfind("./", 0) == 0) key = key.substr(2);
  if (key.rfind("configs/", 0) == 0) key = key.substr(8);
  if (key.size() < 5 || key.compare(key.size() - 5, 5, ".yaml") != 0) key += ".yaml";
  return key;
}

}  // namespace

Expected<ConfigSource> resolve_config(std::string_view name) {
  std::error_code ec;
  const std::filesystem::path path{std::string(name)};
  if (std::filesystem::exists(path, ec)) {
    JP_ASSIGN_OR_RETURN(std::string text, read_file_text(path, 1 << 20));
    return ConfigSource{path.string(), std::move(text)};
  }
  const std::string key = normalised(name);
  for (const auto& config : embedded_configs()) {
    if (key == config.name) return ConfigSource{"configs/" + key + " (embedded)", config.text};
  }
  std::string known;
  for (const auto& config : embedded_configs()) {
    known += (known.empty() ? "" : ", ") + std::string(config.name);
  }
  return Error(std::string(name) + ": no such configuration file, nor an embedded one (" + known +
               ")");
}

std::vector<std::string> embedded_config_names(std::string_view folder) {
  std::vector<std::string> out;
  const std::string prefix = std::string(folder) + "/";
  for (const auto& config : embedded_configs()) {
    const std::string name = config.name;
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string rest = name.substr(prefix.size());
    if (rest.find('/') != std::string::npos) continue;
    out.push_back(rest.substr(0, rest.size() - 5));
  }
  return out;
}

}  // namespace jp::train
