// Typed configuration from YAML files and `--set key=value` overrides (architecture.md §2.7).
// A config struct registers each field once, by dotted key, with a one-line description; the
// registry then loads nested YAML (`model: {d_embed: 128}` and `model.d_embed: 128` both work),
// applies overrides, rejects unknown keys and unparsable values naming the key, and dumps the
// full configuration as YAML text (stored in checkpoints, written to the run folder).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "jp/core/status.h"

namespace jp {

class ConfigRegistry {
 public:
  // Field registration; the references must outlive the registry.
  void add(std::string key, std::string help, bool* value);
  void add(std::string key, std::string help, int64_t* value);
  void add(std::string key, std::string help, int* value);
  void add(std::string key, std::string help, uint64_t* value);
  void add(std::string key, std::string help, double* value);
  void add(std::string key, std::string help, std::string* value);
  void add(std::string key, std::string help, std::vector<double>* value);
  // An enumeration-like choice stored as text; `choices` are the valid spellings.
  void add_choice(std::string key, std::string help, std::string* value,
                  std::vector<std::string> choices);

  // Sets one field from its text form. Errors: unknown key (listing close keys), bad value.
  Status set(std::string_view key, std::string_view value);
  // "key=value"
  Status set_assignment(std::string_view assignment);
  // YAML text or file; `source` names it in errors. With `only`, keys for which it returns
  // false are skipped unread (a section of a larger configuration, e.g. the model keys of the
  // run configuration stored in a checkpoint); every other key must be registered.
  Status load_yaml_text(std::string_view text, const std::string& source,
                        const std::function<bool(std::string_view key)>& only = {});
  Status load_yaml_file(const std::filesystem::path& path);

  // Every field as nested YAML with its description as a comment.
  std::string dump_yaml() const;
  // "key: help" lines (for --help texts).
  std::string describe() const;
  std::vector<std::string> keys() const;
  // The text form of one field; an error for an unknown key.
  Expected<std::string> get(std::string_view key) const;

 private:
  struct Field {
    std::string key;
    std::string help;
    std::function<Status(std::string_view)> set;
    std::function<std::string()> get;
  };
  const Field* find(std::string_view key) const;
  std::vector<Field> fields_;
};

// "key must be in [lo, hi], got v": the check of an integer key, with the limits the architecture
// and this machine class can take (a width of 1e11 would ask for terabytes before failing in
// LibTorch).
Status in_range(const char* key, int64_t value, int64_t lo, int64_t hi);

}  // namespace jp
