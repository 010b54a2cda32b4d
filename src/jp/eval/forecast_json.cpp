// The forecast JSON file, parsed with simdjson's DOM API (error codes only) and written by hand
// with shortest round-trip doubles (std::to_chars), so that a write/read cycle is exact.
#include "jp/eval/forecast_json.h"

#include <simdjson.h>

#include <charconv>
#include <cmath>
#include <string>
#include <unordered_set>
#include <utility>

#include "jp/core/json_path.h"
#include "jp/core/check.h"
#include "jp/core/file_util.h"
#include "jp/eval/number_text.h"

namespace jp::eval {

namespace {

namespace dom = simdjson::dom;

constexpr double kMaxAbsCoordinate_m = 1e9;

using json::Failure;
using json::Result;
using json::fail;
using json::index_segment;
using json::under;

// The elements of a JSON array, counted (simdjson's size() saturates, so it is not trusted).
Result get_array(dom::element value, size_t expected, const char* what, dom::array* out) {
  if (value.get_array().get(*out) != simdjson::SUCCESS) {
    return fail(std::string("expected an array of ") + what);
  }
  size_t count = 0;
  for ([[maybe_unused]] dom::element element : *out) ++count;
  if (count != expected) {
    return fail("expected " + std::to_string(expected) + " " + what + ", got " +
                std::to_string(count));
  }
  return std::nullopt;
}

Result parse_coordinate(dom::element value, double* out) {
  double v = 0.0;
  if (value.get_double().get(v) != simdjson::SUCCESS) return fail("expected a number");
  if (!std::isfinite(v)) return fail("expected a finite number");
  if (std::abs(v) > kMaxAbsCoordinate_m) {
    return fail("coordinate " + number_text(v) + " exceeds the bound of 1e9 m");
  }
  *out = v;
  return std::nullopt;
}

// A [T][2] trajectory into out[0 .. 2T). With `valid`, a null point marks a missing step.
Result parse_trajectory(dom::element value, int num_steps, double* out, uint8_t* valid) {
  dom::array steps;
  if (Result r = get_array(value, num_steps, "steps", &steps)) return r;
  size_t step_idx = 0;
  for (dom::element step : steps) {
    if (valid != nullptr && step.is_null()) {
      valid[step_idx] = 0;
      out[2 * step_idx] = 0.0;
      out[2 * step_idx + 1] = 0.0;
      ++step_idx;
      continue;
    }
    dom::array xy;
    if (Result r = get_array(step, 2, "coordinates [x, y]", &xy)) {
      return under(std::move(r), index_segment(step_idx));
    }
    size_t c = 0;
    for (dom::element coordinate : xy) {
      if (Result r = parse_coordinate(coordinate, &out[2 * step_idx + c])) {
        return under(under(std::move(r), index_segment(c)), index_segment(step_idx));
      }
      ++c;
    }
    if (valid != nullptr) valid[step_idx] = 1;
    ++step_idx;
  }
  return std::nullopt;
}

Result parse_track_ids(dom::element value, std::vector<std::string>* out) {
  dom::array array;
  if (value.get_array().get(array) != simdjson::SUCCESS) return fail("expected an array of ids");
  std::unordered_set<std::string_view> seen;
  size_t index = 0;
  for (dom::element element : array) {
    std::string id;
    std::string_view text;
    int64_t number = 0;
    if (element.get_string().get(text) == simdjson::SUCCESS) {
      id = std::string(text);
    } else if (element.get_int64().get(number) == simdjson::SUCCESS) {
      id = std::to_string(number);  // integer ids are accepted and kept as their decimal text
    } else {
      return under(fail("expected a string track id"), index_segment(index));
    }
    if (id.empty()) return under(fail("empty track id"), index_segment(index));
    out->push_back(std::move(id));
    ++index;
  }
  for (size_t i = 0; i < out->size(); ++i) {
    if (!seen.insert((*out)[i]).second) {
      return under(fail("duplicate track id " + json::quoted((*out)[i])), index_segment(i));
    }
  }
  if (out->empty()) return fail("expected at least one track id");
  return std::nullopt;
}

Result parse_probs(dom::element value, std::vector<double>* out) {
  dom::array array;
  if (value.get_array().get(array) != simdjson::SUCCESS) {
    return fail("expected an array of probabilities");
  }
  size_t index = 0;
  for (dom::element element : array) {
    double p = 0.0;
    if (element.get_double().get(p) != simdjson::SUCCESS || !std::isfinite(p)) {
      return under(fail("expected a finite number"), index_segment(index));
    }
    if (p < 0.0 || p > 1.0) {
      return under(fail("probability " + number_text(p) + " outside [0, 1]"), index_segment(index));
    }
    out->push_back(p);
    ++index;
  }
  return std::nullopt;
}

// One scenario entry; `scenario_id` is filled as soon as it is known (for the message).
Result parse_entry(dom::element value, const ForecastReadOptions& options, Forecast* out) {
  dom::object object;
  if (value.get_object().get(object) != simdjson::SUCCESS) return fail("expected an object");
  std::optional<dom::element> id, tracks, pred, probs, gt;
  for (dom::key_value_pair field : object) {
    if (field.key == "scenario_id") {
      id = field.value;
    } else if (field.key == "track_ids") {
      tracks = field.value;
    } else if (field.key == "pred") {
      pred = field.value;
    } else if (field.key == "probs") {
      probs = field.value;
    } else if (field.key == "gt") {
      gt = field.value;
    }
  }
  if (!id) return fail("missing key 'scenario_id'");
  std::string_view id_text;
  if (id->get_string().get(id_text) != simdjson::SUCCESS) {
    return under(fail("expected a string"), ".scenario_id");
  }
  if (id_text.empty()) return under(fail("empty scenario id"), ".scenario_id");
  out->scenario_id = std::string(id_text);
  if (!tracks) return fail("missing key 'track_ids'");
  if (!pred) return fail("missing key 'pred'");
  if (!probs) return fail("missing key 'probs'");
  if (gt && gt->is_null()) gt.reset();
  if (!gt && options.require_gt) return fail("missing key 'gt'");

  if (Result r = parse_track_ids(*tracks, &out->track_ids)) return under(std::move(r), "track_ids");
  const int num_actors = out->num_actors();
  if (Result r = parse_probs(*probs, &out->probs)) return under(std::move(r), "probs");
  const int num_worlds = static_cast<int>(out->probs.size());
  if (num_worlds == 0) return under(fail("expected at least one world probability"), "probs");
  if (options.num_worlds && num_worlds != *options.num_worlds) {
    return under(fail("expected K = " + std::to_string(*options.num_worlds) + " worlds, got " +
                      std::to_string(num_worlds)),
                 "probs");
  }
  if (!probabilities_sum_to_one(out->probs)) {
    double sum = 0.0;
    for (const double p : out->probs) sum += p;
    return under(fail("probabilities sum to " + number_text(sum) + ", not 1"), "probs");
  }
  out->num_worlds = num_worlds;
  out->num_steps = options.num_steps;
  const size_t stride = static_cast<size_t>(options.num_steps) * 2;

  dom::array worlds;
  if (Result r = get_array(*pred, num_worlds, "worlds (one per probability)", &worlds)) {
    return under(std::move(r), "pred");
  }
  out->pred_W.resize(static_cast<size_t>(num_worlds) * num_actors * stride);
  size_t world_idx = 0;
  for (dom::element world : worlds) {
    const std::string world_path = "pred" + index_segment(world_idx);
    dom::array actors;
    if (Result r = get_array(world, num_actors, "actors (one per track id)", &actors)) {
      return under(std::move(r), world_path);
    }
    size_t actor_idx = 0;
    for (dom::element actor : actors) {
      double* dst = out->pred_W.data() + (world_idx * num_actors + actor_idx) * stride;
      if (Result r = parse_trajectory(actor, options.num_steps, dst, nullptr)) {
        return under(under(std::move(r), index_segment(actor_idx)), world_path);
      }
      ++actor_idx;
    }
    ++world_idx;
  }

  if (gt) {
    dom::array actors;
    if (Result r = get_array(*gt, num_actors, "actors (one per track id)", &actors)) {
      return under(std::move(r), "gt");
    }
    GroundTruth truth;
    truth.positions_W.resize(num_actors * stride);
    truth.valid.resize(static_cast<size_t>(num_actors) * options.num_steps);
    size_t actor_idx = 0;
    for (dom::element actor : actors) {
      if (Result r = parse_trajectory(actor, options.num_steps,
                                      truth.positions_W.data() + actor_idx * stride,
                                      truth.valid.data() + actor_idx * options.num_steps)) {
        return under(under(std::move(r), index_segment(actor_idx)), "gt");
      }
      ++actor_idx;
    }
    out->gt = std::move(truth);
  }
  return std::nullopt;
}

// JSON has no NaN or Infinity; Python's json module writes them anyway. Named explicitly in the
// error because simdjson's own message for them is generic.
bool has_non_json_number(std::string_view text) {
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (text.substr(i, 3) == "NaN" || text.substr(i, 8) == "Infinity") {
      return true;
    }
  }
  return false;
}

void append_double(std::string* out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  JP_CHECK(result.ec == std::errc(), "to_chars failed");
  out->append(buffer, result.ptr);
}

void append_string(std::string* out, std::string_view text) {
  out->push_back('"');
  for (const char ch : text) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out->push_back('\\');
      out->push_back(ch);
    } else if (c < 0x20) {
      static constexpr char kHex[] = "0123456789abcdef";
      out->append("\\u00");
      out->push_back(kHex[c >> 4]);
      out->push_back(kHex[c & 0xF]);
    } else {
      out->push_back(ch);
    }
  }
  out->push_back('"');
}

void append_trajectory(std::string* out, const double* xy, int num_steps, const uint8_t* valid) {
  out->push_back('[');
  for (int step_idx = 0; step_idx < num_steps; ++step_idx) {
    if (step_idx > 0) out->push_back(',');
    if (valid != nullptr && !valid[step_idx]) {
      out->append("null");
      continue;
    }
    out->push_back('[');
    append_double(out, xy[2 * step_idx]);
    out->push_back(',');
    append_double(out, xy[2 * step_idx + 1]);
    out->push_back(']');
  }
  out->push_back(']');
}

}  // namespace

Expected<std::vector<Forecast>> parse_forecasts_json(std::string_view text, const std::string& name,
                                                     const ForecastReadOptions& options) {
  if (options.num_steps < 1) return Error{name + ": invalid number of steps requested"};
  dom::parser parser;
  dom::element root;
  if (const auto error = parser.parse(text.data(), text.size()).get(root)) {
    if (has_non_json_number(text)) {
      return Error{name + ": invalid JSON: NaN or Infinity is not a JSON number"};
    }
    return Error{name + ": invalid JSON: " + simdjson::error_message(error)};
  }
  dom::array entries;
  dom::object wrapper;
  if (root.get_object().get(wrapper) == simdjson::SUCCESS) {
    dom::element scenarios;
    if (wrapper["scenarios"].get(scenarios) != simdjson::SUCCESS ||
        scenarios.get_array().get(entries) != simdjson::SUCCESS) {
      return Error{name + ": expected a list of scenario forecasts (or {\"scenarios\": [...]})"};
    }
  } else if (root.get_array().get(entries) != simdjson::SUCCESS) {
    return Error{name + ": expected a list of scenario forecasts at the top level"};
  }
  std::vector<Forecast> forecasts;
  std::unordered_set<std::string> seen_ids;
  size_t index = 0;
  for (dom::element entry : entries) {
    Forecast forecast;
    if (Result r = parse_entry(entry, options, &forecast)) {
      std::string message = name + ": " + index_segment(index);
      if (!forecast.scenario_id.empty())
        message += " (scenario " + json::quoted(forecast.scenario_id) + ")";
      message += ": ";
      if (!r->path.empty()) message += r->path + ": ";
      message += r->cause;
      return Error{std::move(message)};
    }
    if (!seen_ids.insert(forecast.scenario_id).second) {
      return Error{name + ": " + index_segment(index) + ": duplicate scenario " +
                   json::quoted(forecast.scenario_id)};
    }
    forecasts.push_back(std::move(forecast));
    ++index;
  }
  return forecasts;
}

Expected<std::vector<Forecast>> read_forecasts_json(const std::filesystem::path& path,
                                                    const ForecastReadOptions& options) {
  JP_ASSIGN_OR_RETURN(const std::string text, read_file_text(path));
  return parse_forecasts_json(text, path.string(), options);
}

std::string forecasts_to_json(std::span<const Forecast> forecasts) {
  std::string out;
  size_t values = 0;
  for (const Forecast& f : forecasts)
    values += f.pred_W.size() + (f.gt ? f.gt->positions_W.size() : 0);
  out.reserve(values * 20 + forecasts.size() * 128 + 2);
  out.push_back('[');
  for (size_t i = 0; i < forecasts.size(); ++i) {
    const Forecast& f = forecasts[i];
    ForecastChecks checks;
    checks.num_steps = f.num_steps;
    const Status status = validate(f, checks);
    JP_CHECK(status.is_ok(), "forecasts_to_json: ", status.is_ok() ? "" : status.message());
    if (i > 0) out.push_back(',');
    out.append("\n{\"scenario_id\":");
    append_string(&out, f.scenario_id);
    out.append(",\"track_ids\":[");
    for (size_t a = 0; a < f.track_ids.size(); ++a) {
      if (a > 0) out.push_back(',');
      append_string(&out, f.track_ids[a]);
    }
    out.append("],\"probs\":[");
    for (int k = 0; k < f.num_worlds; ++k) {
      if (k > 0) out.push_back(',');
      append_double(&out, f.probs[k]);
    }
    out.append("],\"pred\":[");
    for (int k = 0; k < f.num_worlds; ++k) {
      if (k > 0) out.push_back(',');
      out.push_back('[');
      for (int a = 0; a < f.num_actors(); ++a) {
        if (a > 0) out.push_back(',');
        append_trajectory(&out, f.trajectory(k, a).data(), f.num_steps, nullptr);
      }
      out.push_back(']');
    }
    out.push_back(']');
    if (f.gt) {
      out.append(",\"gt\":[");
      for (int a = 0; a < f.num_actors(); ++a) {
        if (a > 0) out.push_back(',');
        append_trajectory(&out, f.gt_trajectory(a).data(), f.num_steps, f.gt_valid(a).data());
      }
      out.push_back(']');
    }
    out.push_back('}');
  }
  out.append("\n]\n");
  return out;
}

Status write_forecasts_json(const std::filesystem::path& path,
                            std::span<const Forecast> forecasts) {
  return write_file_atomic(path, forecasts_to_json(forecasts));
}

}  // namespace jp::eval
