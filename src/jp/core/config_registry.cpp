#include "jp/core/config_registry.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "jp/core/file_util.h"

namespace jp {

std::string trim_blanks(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return std::string(s);
}

namespace {


template <typename T>
Status parse_integer(std::string_view text, T* out) {
  const std::string t = trim_blanks(text);
  T value{};
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), value);
  if (ec != std::errc() || ptr != t.data() + t.size() || t.empty()) {
    return Error{"'" + t + "' is not an integer in range"};
  }
  *out = value;
  return {};
}

Status parse_double(std::string_view text, double* out) {
  const std::string t = trim_blanks(text);
  if (t.empty()) return Error{"empty value, expected a number"};
  char* end = nullptr;
  const double value = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || !std::isfinite(value)) {
    return Error{"'" + t + "' is not a finite number"};
  }
  *out = value;
  return {};
}

}  // namespace

std::string format_config_number(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.17g", v);
  // Shortest text that reads back to the same double.
  for (int precision = 1; precision <= 17; ++precision) {
    char shorter[64];
    std::snprintf(shorter, sizeof(shorter), "%.*g", precision, v);
    if (std::strtod(shorter, nullptr) == v) return shorter;
  }
  return buffer;
}

namespace {

std::string format_double(double v) { return format_config_number(v); }

// Walks a YAML node, calling `leaf(dotted_key, scalar_text_or_flow_sequence)` for each value.
Status walk(const YAML::Node& node, const std::string& prefix,
            const std::function<Status(const std::string&, const std::string&)>& leaf) {
  if (node.IsMap()) {
    for (const auto& item : node) {
      const std::string key = item.first.as<std::string>();
      JP_RETURN_IF_ERROR(walk(item.second, prefix.empty() ? key : prefix + "." + key, leaf));
    }
    return {};
  }
  if (node.IsSequence()) {
    std::string joined;
    for (const auto& element : node) {
      if (!element.IsScalar()) return Error{prefix + ": lists must hold plain values"};
      if (!joined.empty()) joined += ",";
      joined += element.as<std::string>();
    }
    return leaf(prefix, joined);
  }
  if (node.IsNull()) return Error{prefix + ": no value"};
  return leaf(prefix, node.as<std::string>());
}

}  // namespace

FieldRef<bool> ConfigRegistry::add(std::string key, std::string help, bool* value) {
  fields_.push_back({std::move(key), std::move(help),
                     [value](std::string_view text) -> Status {
                       const std::string t = trim_blanks(text);
                       if (t == "true" || t == "1" || t == "yes" || t == "on") {
                         *value = true;
                       } else if (t == "false" || t == "0" || t == "no" || t == "off") {
                         *value = false;
                       } else {
                         return Error{"'" + t + "' is not a boolean (true/false)"};
                       }
                       return {};
                     },
                     [value] { return std::string(*value ? "true" : "false"); }, {}});
  return FieldRef<bool>(*this, value);
}

FieldRef<int64_t> ConfigRegistry::add(std::string key, std::string help, int64_t* value) {
  fields_.push_back({std::move(key), std::move(help),
                     [value](std::string_view t) { return parse_integer(t, value); },
                     [value] { return std::to_string(*value); }, {}});
  return FieldRef<int64_t>(*this, value);
}

FieldRef<int> ConfigRegistry::add(std::string key, std::string help, int* value) {
  fields_.push_back({std::move(key), std::move(help),
                     [value](std::string_view t) { return parse_integer(t, value); },
                     [value] { return std::to_string(*value); }, {}});
  return FieldRef<int>(*this, value);
}

FieldRef<uint64_t> ConfigRegistry::add(std::string key, std::string help, uint64_t* value) {
  fields_.push_back({std::move(key), std::move(help),
                     [value](std::string_view t) { return parse_integer(t, value); },
                     [value] { return std::to_string(*value); }, {}});
  return FieldRef<uint64_t>(*this, value);
}

FieldRef<double> ConfigRegistry::add(std::string key, std::string help, double* value) {
  fields_.push_back({std::move(key), std::move(help),
                     [value](std::string_view t) { return parse_double(t, value); },
                     [value] { return format_double(*value); }, {}});
  return FieldRef<double>(*this, value);
}

FieldRef<std::string> ConfigRegistry::add(std::string key, std::string help, std::string* value) {
  fields_.push_back({std::move(key), std::move(help),
                     [value](std::string_view t) -> Status {
                       *value = trim_blanks(t);
                       return {};
                     },
                     [value] { return "\"" + *value + "\""; }, {}});
  return FieldRef<std::string>(*this, value);
}

FieldRef<std::vector<double>> ConfigRegistry::add(std::string key, std::string help,
                                                  std::vector<double>* value) {
  fields_.push_back({std::move(key), std::move(help),
                     [value](std::string_view text) -> Status {
                       std::string t = trim_blanks(text);
                       if (!t.empty() && t.front() == '[' && t.back() == ']') {
                         t = t.substr(1, t.size() - 2);
                       }
                       std::vector<double> parsed;
                       std::stringstream items(t);
                       std::string item;
                       while (std::getline(items, item, ',')) {
                         double v = 0;
                         JP_RETURN_IF_ERROR(parse_double(item, &v));
                         parsed.push_back(v);
                       }
                       *value = std::move(parsed);
                       return {};
                     },
                     [value] {
                       std::string out = "[";
                       for (size_t i = 0; i < value->size(); ++i) {
                         out += (i ? ", " : "") + format_double((*value)[i]);
                       }
                       return out + "]";
                     }, {}});
  return FieldRef<std::vector<double>>(*this, value);
}

void ConfigRegistry::add_check(std::function<Status()> check) {
  fields_.back().checks.push_back(std::move(check));
}

Status ConfigRegistry::validate() const {
  for (const auto& field : fields_) {
    for (const auto& check : field.checks) {
      if (Status status = check(); !status) {
        const std::string& cause = status.message();
        return Error(field.key + (cause.starts_with(':') ? "" : " ") + cause);
      }
    }
  }
  return {};
}

const ConfigRegistry::Field* ConfigRegistry::find(std::string_view key) const {
  for (const auto& field : fields_) {
    if (field.key == key) return &field;
  }
  return nullptr;
}

Status ConfigRegistry::set(std::string_view key, std::string_view value) {
  const Field* field = find(key);
  if (field == nullptr) {
    // Suggest keys sharing the last component or the section.
    const std::string k(key);
    const auto dot = k.rfind('.');
    const std::string last = dot == std::string::npos ? k : k.substr(dot + 1);
    std::string near;
    for (const auto& f : fields_) {
      if (f.key.find(last) != std::string::npos) near += (near.empty() ? "" : ", ") + f.key;
    }
    return Error{"unknown configuration key '" + k + "'" +
                 (near.empty() ? "" : " (did you mean: " + near + "?)")};
  }
  const Status status = field->set(value);
  if (!status) return Error{std::string(key) + ": " + status.message()};
  return {};
}

Status ConfigRegistry::set_assignment(std::string_view assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos || eq == 0) {
    return Error{"--set expects key=value, got '" + std::string(assignment) + "'"};
  }
  return set(trim_blanks(assignment.substr(0, eq)), assignment.substr(eq + 1));
}

Status ConfigRegistry::load_yaml_text(std::string_view text, const std::string& source,
                                      const std::function<bool(std::string_view key)>& only) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    return Error{source + ": not valid YAML: " + e.msg + " (line " +
                 std::to_string(e.mark.line + 1) + ")"};
  }
  if (root.IsNull()) {
    return Error{source + ": no configuration keys (an empty file; give the keys to set, e.g. "
                 "configs/simpl.yaml)"};
  }
  if (!root.IsMap()) return Error{source + ": expected a mapping of configuration keys"};
  // A key given twice (also `model: {d_embed: ..}` beside `model.d_embed: ..`) is an error: YAML
  // parsers differ in which value wins, and a reader of the file cannot tell either.
  std::map<std::string, int> seen;
  const Status status = walk(root, "", [&](const std::string& key, const std::string& value) {
    if (seen[key]++ > 0) return Status(Error{key + ": given twice"});
    if (only && !only(key)) return Status();
    return set(key, value);
  });
  if (!status) return Error{source + ": " + status.message()};
  return {};
}

Status ConfigRegistry::load_yaml_file(const std::filesystem::path& path) {
  JP_ASSIGN_OR_RETURN(const std::string text, read_file_text(path, 1 << 20));
  return load_yaml_text(text, path.string());
}

std::string ConfigRegistry::dump_yaml() const {
  // Group by first component, in registration order.
  std::vector<std::string> sections;
  std::map<std::string, std::vector<const Field*>> by_section;
  for (const auto& f : fields_) {
    const auto dot = f.key.find('.');
    const std::string section = dot == std::string::npos ? "" : f.key.substr(0, dot);
    if (!by_section.count(section)) sections.push_back(section);
    by_section[section].push_back(&f);
  }
  std::string out;
  for (const auto& section : sections) {
    if (!section.empty()) out += section + ":\n";
    for (const Field* f : by_section[section]) {
      const std::string name = section.empty() ? f->key : f->key.substr(section.size() + 1);
      out += (section.empty() ? "" : "  ") + name + ": " + f->get() + "  # " + f->help + "\n";
    }
  }
  return out;
}

std::string ConfigRegistry::describe() const {
  std::string out;
  for (const auto& f : fields_) out += "  " + f.key + " = " + f.get() + "  (" + f.help + ")\n";
  return out;
}

Expected<std::string> ConfigRegistry::get(std::string_view key) const {
  const Field* field = find(key);
  if (!field) return Error{"unknown configuration key '" + std::string(key) + "'"};
  return field->get();
}

std::vector<std::string> ConfigRegistry::keys() const {
  std::vector<std::string> out;
  for (const auto& f : fields_) out.push_back(f.key);
  return out;
}

}  // namespace jp
