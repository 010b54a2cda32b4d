// Typed configuration from YAML files and `--set key=value` overrides (architecture.md §2.7).
// A config struct registers each field once, by dotted key, with a one-line description; the
// registry then loads nested YAML (`model: {d_embed: 128}` and `model.d_embed: 128` both work),
// applies overrides, rejects unknown keys and unparsable values naming the key, and dumps the
// full configuration as YAML text (stored in checkpoints, written to the run folder).
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "jp/core/enum_names.h"
#include "jp/core/status.h"

namespace jp {

// `text` without leading and trailing blanks and tabs.
std::string trim_blanks(std::string_view text);
// A number as the configuration prints it (integers exactly; doubles shortest round-trip).
std::string format_config_number(double value);
inline std::string format_config_number(int64_t value) { return std::to_string(value); }
inline std::string format_config_number(int value) { return std::to_string(value); }
inline std::string format_config_number(uint64_t value) { return std::to_string(value); }

class ConfigRegistry;

// What add() returns: attaches the checks of the field just registered, so that a key's type,
// default (the field's initial value), help and valid values are declared in one place. The
// checks run in ConfigRegistry::validate(), after every file and override is applied.
template <typename T>
class FieldRef {
 public:
  FieldRef(ConfigRegistry& registry, const T* value) : registry_(&registry), value_(value) {}
  // Integers: "KEY must be in [lo, hi], got v". Floating point: also finite.
  FieldRef& in(T lo, T hi);
  // Floating point: "KEY must be a finite number >= lo, got v".
  FieldRef& at_least(T lo);
  // Floating point: "KEY must be a finite number > lo, got v".
  FieldRef& greater_than(T lo);
  // Any check of the value; an error reads "KEY <its message>" ("KEY: cause" from ": cause").
  FieldRef& check(std::function<Status(const T&)> check);

 private:
  ConfigRegistry* registry_;
  const T* value_;
};

class ConfigRegistry {
 public:
  // Field registration; the references must outlive the registry.
  FieldRef<bool> add(std::string key, std::string help, bool* value);
  FieldRef<int64_t> add(std::string key, std::string help, int64_t* value);
  FieldRef<int> add(std::string key, std::string help, int* value);
  FieldRef<uint64_t> add(std::string key, std::string help, uint64_t* value);
  FieldRef<double> add(std::string key, std::string help, double* value);
  FieldRef<std::string> add(std::string key, std::string help, std::string* value);
  FieldRef<std::vector<double>> add(std::string key, std::string help, std::vector<double>* value);
  // An enumeration, stored typed; `names` (core/enum_names.h) gives its spellings, which the help
  // lists ("help: a | b"). A value not in the table is "'x' is not one of: a, b".
  template <typename E>
  FieldRef<E> add_enum(std::string key, std::string help, E* value, EnumNames<E> names) {
    return add_field(
        std::move(key), help + ": " + enum_choices(names, " | "),
        [value, names](std::string_view text) -> Status {
          const std::string t = trim_blanks(text);
          const auto parsed = parse_enum(names, t);
          if (!parsed) return Error{"'" + t + "' is not one of: " + enum_choices(names)};
          *value = *parsed;
          return {};
        },
        [value, names] { return std::string(enum_name(names, *value)); }, value);
  }
  // Any other type: `set` parses the text form (its error is prefixed with the key), `get` gives
  // it back (dumps, describe(), identity checks).
  template <typename T>
  FieldRef<T> add_field(std::string key, std::string help,
                        std::function<Status(std::string_view)> set,
                        std::function<std::string()> get, const T* value) {
    fields_.push_back({std::move(key), std::move(help), std::move(set), std::move(get), {}});
    return FieldRef<T>(*this, value);
  }
  // Adds a check to the field registered last (FieldRef's checks); its error is prefixed with
  // the key.
  void add_check(std::function<Status()> check);
  // Every field's checks in registration order; the first failure, naming its key.
  Status validate() const;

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
    std::vector<std::function<Status()>> checks;
  };
  const Field* find(std::string_view key) const;
  std::vector<Field> fields_;
};

template <typename T>
FieldRef<T>& FieldRef<T>::check(std::function<Status(const T&)> check) {
  registry_->add_check([value = value_, check = std::move(check)] { return check(*value); });
  return *this;
}

template <typename T>
FieldRef<T>& FieldRef<T>::in(T lo, T hi) {
  return check([lo, hi](const T& v) -> Status {
    bool ok = v >= lo && v <= hi;
    if constexpr (std::is_floating_point_v<T>) ok = ok && std::isfinite(v);
    if (ok) return {};
    return Error("must be in [" + format_config_number(lo) + ", " + format_config_number(hi) +
                 "], got " + format_config_number(v));
  });
}

template <typename T>
FieldRef<T>& FieldRef<T>::at_least(T lo) {
  static_assert(std::is_floating_point_v<T>, "at_least is for floating-point keys; use in()");
  return check([lo](const T& v) -> Status {
    if (std::isfinite(v) && v >= lo) return {};
    return Error("must be a finite number >= " + format_config_number(lo) + ", got " +
                 format_config_number(v));
  });
}

template <typename T>
FieldRef<T>& FieldRef<T>::greater_than(T lo) {
  static_assert(std::is_floating_point_v<T>, "greater_than is for floating-point keys; use in()");
  return check([lo](const T& v) -> Status {
    if (std::isfinite(v) && v > lo) return {};
    return Error("must be a finite number > " + format_config_number(lo) + ", got " +
                 format_config_number(v));
  });
}

}  // namespace jp
