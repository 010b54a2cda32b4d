#include "jp/synth/interaction_label.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "jp/av2/types.h"
#include "jp/core/file_util.h"

namespace jp::synth {

namespace {

using Json = nlohmann::json;

constexpr const char* kKeys[] = {"format", "scenario_id", "kind", "actors",
                                 "conflict_point", "outcome", "pass_steps"};

std::string number_text(double value) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.3f", value);
  return text;
}

// Appends a JSON string literal (ids are plain ASCII; quotes, backslashes and controls escaped).
void append_string(std::string& out, std::string_view text) { out += Json(std::string(text)).dump(); }

}  // namespace

std::string_view to_string(InteractionLabelKind kind) {
  switch (kind) {
    case InteractionLabelKind::kJunctionOrder: return "junction_order";
    case InteractionLabelKind::kMergeOrder: return "merge_order";
  }
  return "junction_order";
}

std::optional<InteractionLabelKind> parse_interaction_label_kind(std::string_view text) {
  if (text == "junction_order") return InteractionLabelKind::kJunctionOrder;
  if (text == "merge_order") return InteractionLabelKind::kMergeOrder;
  return std::nullopt;
}

Status InteractionLabel::validate() const {
  if (scenario_id.empty()) return Status::error("scenario_id: empty");
  for (int i = 0; i < 2; ++i) {
    if (actors[static_cast<size_t>(i)].empty()) return Status::error("actors: empty track id");
  }
  if (actors[0] == actors[1]) return Status::error("actors: the same track id twice");
  if (!std::isfinite(conflict_point[0]) || !std::isfinite(conflict_point[1])) {
    return Status::error("conflict_point: not finite");
  }
  if (outcome != 0 && outcome != 1) {
    return Status::error("outcome: must be 0 or 1, got " + std::to_string(outcome));
  }
  for (int i = 0; i < 2; ++i) {
    const int step = pass_steps[static_cast<size_t>(i)];
    if (step < av2::kNumObservedSteps || step >= av2::kNumTimesteps) {
      return Status::error("pass_steps: " + std::to_string(step) + " outside [" +
                           std::to_string(av2::kNumObservedSteps) + ", " +
                           std::to_string(av2::kNumTimesteps - 1) + "]");
    }
  }
  if (!(pass_steps[static_cast<size_t>(outcome)] < pass_steps[static_cast<size_t>(1 - outcome)])) {
    return Status::error("pass_steps: actor " + std::to_string(outcome) +
                         " (the outcome) does not pass strictly first");
  }
  return Status::ok();
}

std::string interaction_label_file_name(std::string_view scenario_id) {
  return "interaction_" + std::string(scenario_id) + ".json";
}

std::string interaction_label_to_json(const InteractionLabel& label) {
  std::string out = "{\n  \"format\": ";
  append_string(out, kInteractionLabelFormat);
  out += ",\n  \"scenario_id\": ";
  append_string(out, label.scenario_id);
  out += ",\n  \"kind\": ";
  append_string(out, to_string(label.kind));
  out += ",\n  \"actors\": [";
  append_string(out, label.actors[0]);
  out += ", ";
  append_string(out, label.actors[1]);
  out += "],\n  \"conflict_point\": [" + number_text(label.conflict_point[0]) + ", " +
         number_text(label.conflict_point[1]) + "],\n  \"outcome\": " +
         std::to_string(label.outcome) + ",\n  \"pass_steps\": [" +
         std::to_string(label.pass_steps[0]) + ", " + std::to_string(label.pass_steps[1]) + "]\n}\n";
  return out;
}

Expected<InteractionLabel> parse_interaction_label(std::string_view text, const std::string& source) {
  auto fail = [&](const std::string& what) -> Expected<InteractionLabel> {
    return Error{source + ": " + what};
  };
  Json doc;
  try {
    doc = Json::parse(text.begin(), text.end());
  } catch (const Json::exception& e) {
    return fail(std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object()) return fail("not a JSON object");
  for (const auto& item : doc.items()) {
    bool known = false;
    for (const char* key : kKeys) known = known || item.key() == key;
    if (!known) return fail(item.key() + ": unknown field");
  }
  for (const char* key : kKeys) {
    if (!doc.contains(key)) return fail(std::string(key) + ": missing");
  }
  InteractionLabel label;
  const Json& format = doc["format"];
  if (!format.is_string() || format.get<std::string>() != kInteractionLabelFormat) {
    return fail("format: expected \"" + std::string(kInteractionLabelFormat) + "\", got " + format.dump());
  }
  const Json& id = doc["scenario_id"];
  if (!id.is_string()) return fail("scenario_id: not a string");
  label.scenario_id = id.get<std::string>();
  const Json& kind = doc["kind"];
  if (!kind.is_string()) return fail("kind: not a string");
  const auto parsed_kind = parse_interaction_label_kind(kind.get<std::string>());
  if (!parsed_kind) {
    return fail("kind: unknown kind " + kind.dump() + " (valid: junction_order, merge_order)");
  }
  label.kind = *parsed_kind;
  const Json& actors = doc["actors"];
  if (!actors.is_array() || actors.size() != 2 || !actors[0].is_string() || !actors[1].is_string()) {
    return fail("actors: expected two track id strings");
  }
  label.actors = {actors[0].get<std::string>(), actors[1].get<std::string>()};
  const Json& point = doc["conflict_point"];
  if (!point.is_array() || point.size() != 2 || !point[0].is_number() || !point[1].is_number()) {
    return fail("conflict_point: expected two numbers [x, y]");
  }
  label.conflict_point = {point[0].get<double>(), point[1].get<double>()};
  const Json& outcome = doc["outcome"];
  if (!outcome.is_number_integer()) return fail("outcome: expected the integer 0 or 1");
  label.outcome = outcome.get<int>();
  const Json& steps = doc["pass_steps"];
  if (!steps.is_array() || steps.size() != 2 || !steps[0].is_number_integer() ||
      !steps[1].is_number_integer()) {
    return fail("pass_steps: expected two integer timesteps");
  }
  label.pass_steps = {steps[0].get<int>(), steps[1].get<int>()};
  if (Status status = label.validate(); !status) return fail(status.message());
  return label;
}

Status write_interaction_label(const InteractionLabel& label, const std::filesystem::path& path) {
  if (Status status = label.validate(); !status) {
    return Status::error(path.string() + ": " + status.message());
  }
  return write_file_atomic(path, interaction_label_to_json(label));
}

Expected<InteractionLabel> read_interaction_label(const std::filesystem::path& path) {
  JP_ASSIGN_OR_RETURN(const std::string text, read_file_text(path, uint64_t{1} << 20));
  auto label = parse_interaction_label(text, path.string());
  if (!label) return label;
  const std::string name = path.filename().string();
  const std::string prefix = "interaction_";
  const std::string suffix = ".json";
  if (name.size() > prefix.size() + suffix.size() && name.starts_with(prefix) && name.ends_with(suffix)) {
    const std::string file_id = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
    if (file_id != label->scenario_id) {
      return Error{path.string() + ": scenario_id: \"" + label->scenario_id +
                   "\" does not match the file name"};
    }
  }
  return label;
}

}  // namespace jp::synth
