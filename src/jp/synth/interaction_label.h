// The interaction label of a scene of the interaction benchmark (`jointpred synth --preset
// interaction`, docs/synth.md): which two actors met at which conflict point and which of them
// passed it first. Written next to the scenario of the train and val splits as
// `<split>/<id>/interaction_<id>.json`:
//   {
//     "format": "jointpred-interaction/1",
//     "scenario_id": "<id>",
//     "kind": "junction_order",            // or "merge_order"
//     "actors": ["<track id A>", "<track id B>"],
//     "conflict_point": [x_city, y_city],  // m, city frame
//     "outcome": 0,                        // 0: actors[0] passed first, 1: actors[1]
//     "pass_steps": [54, 71]               // first timestep each came within 2 m of the point
//   }
// pass_steps[outcome] < pass_steps[1 - outcome], both in [50, 109] (after the observed past).
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "jp/core/status.h"

namespace jp::synth {

inline constexpr std::string_view kInteractionLabelFormat = "jointpred-interaction/1";
// An actor "passes" the conflict point at the first timestep its noise-free centre is this close.
inline constexpr double kPassRadiusM = 2.0;

enum class InteractionLabelKind : uint8_t {
  kJunctionOrder,  // two road users whose junction connectors cross
  kMergeOrder,     // two road users whose lanes join (on-ramp, or two turns into one lane)
};
std::string_view to_string(InteractionLabelKind kind);
std::optional<InteractionLabelKind> parse_interaction_label_kind(std::string_view text);

struct InteractionLabel {
  std::string scenario_id;
  InteractionLabelKind kind = InteractionLabelKind::kJunctionOrder;
  std::array<std::string, 2> actors;          // track ids as in the scenario's parquet
  std::array<double, 2> conflict_point = {0.0, 0.0};  // city frame, m (rounded to 1 mm)
  int outcome = 0;                            // index into actors of the one that passed first
  std::array<int, 2> pass_steps = {0, 0};     // per actor

  // Names the first field that breaks the rules above.
  Status validate() const;
};

// File name of the label of a scenario: "interaction_<id>.json".
std::string interaction_label_file_name(std::string_view scenario_id);

// The JSON text (fixed key order, two-space indent, trailing newline).
std::string interaction_label_to_json(const InteractionLabel& label);
// Parses and validates every field; errors read "<source>: <field>: <cause>".
Expected<InteractionLabel> parse_interaction_label(std::string_view text, const std::string& source);

// Written atomically (temporary file, then rename). Refuses an invalid label.
Status write_interaction_label(const InteractionLabel& label, const std::filesystem::path& path);
// Reads and validates a label file; when the file is named interaction_<id>.json, <id> must be
// its scenario_id. Errors name the file and the cause.
Expected<InteractionLabel> read_interaction_label(const std::filesystem::path& path);

}  // namespace jp::synth
