// `jointpred export --checkpoint F --format simpl-ckpt|state-dict --out FILE`: a trained model in
// files the Python side loads.
//   simpl-ckpt  the SIMPL reference's own checkpoint format ({epoch, state_dict, opt_state}, the
//               reference's parameter names and shapes): its train/evaluation code loads it
//               unchanged. Only for the reference's SIMPL architecture (every tensor of the
//               default SIMPL, by name and shape); anything else is one line pointing to
//               state-dict.
//   state-dict  any model: a plain {name: tensor} OrderedDict, plus FILE.json describing the
//               architecture (the run's configuration, every parameter's name, shape and dtype).
// The input is a jointpred checkpoint, a reference checkpoint or a plain state dict.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "jp/cli/command.h"
#include "jp/core/file_util.h"
#include "jp/models/simpl/simpl_model.h"
#include "jp/serialize/checkpoint.h"
#include "jp/serialize/file_digest.h"

namespace jp::cli {

namespace {

struct ExportOptions {
  std::string checkpoint;
  std::string format;
  std::string out;
};

// What any input format holds: the tensors, and when the file has them the optimizer state,
// the epoch and the run's configuration.
struct Source {
  serialize::StateDict model;
  std::optional<serialize::AdamState> optimizer;
  int64_t epoch = 0;
  std::string config_text;  // jointpred checkpoints only
  std::string kind;         // "jointpred checkpoint", "SIMPL reference checkpoint", "state dict"
};

Source read_source(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw CommandError(path + ": no such file");
  Source source;
  auto ours = serialize::load_checkpoint(path);
  if (ours) {
    source.model = std::move(ours->model);
    source.optimizer = std::move(ours->optimizer);
    source.epoch = ours->epoch;
    source.config_text = std::move(ours->config_text);
    source.kind = "jointpred checkpoint";
    return source;
  }
  auto reference = serialize::read_reference_checkpoint(path);
  if (reference) {
    source.model = std::move(reference->state_dict);
    source.optimizer = std::move(reference->opt_state);
    source.epoch = reference->epoch;
    source.kind = "SIMPL reference checkpoint";
    return source;
  }
  auto plain = serialize::read_state_dict_file(path);
  if (!plain) {
    throw CommandError(path + ": not a jointpred checkpoint, a SIMPL checkpoint or a state dict (" +
                       plain.error() + ")");
  }
  source.model = std::move(*plain);
  source.kind = "state dict";
  return source;
}

// Empty when `model` holds exactly the reference SIMPL's tensors (names, order and shapes),
// else the first difference.
std::string reference_mismatch(const serialize::StateDict& model) {
  const models::SimplModel reference;
  const serialize::StateDict expected = serialize::module_state_dict(*reference);
  if (model.size() != expected.size()) {
    return std::to_string(model.size()) + " tensors, the reference SIMPL has " +
           std::to_string(expected.size());
  }
  for (size_t i = 0; i < model.size(); ++i) {
    const auto& [name, tensor] = model[i];
    const auto& [want_name, want] = expected[i];
    if (name != want_name) {
      return "tensor " + std::to_string(i) + " is '" + name + "', the reference's is '" +
             want_name + "'";
    }
    if (tensor.sizes() != want.sizes()) {
      std::string got = "[", ref = "[";
      for (auto s : tensor.sizes()) got += (got.size() > 1 ? ", " : "") + std::to_string(s);
      for (auto s : want.sizes()) ref += (ref.size() > 1 ? ", " : "") + std::to_string(s);
      return "'" + name + "' is " + got + "], the reference's " + ref + "]";
    }
  }
  return {};
}

// A fresh Adam state for a file without one: the reference's optimizer defaults (lr 1e-3, Adam's
// betas and eps), no moments yet, one group of every parameter.
serialize::AdamState fresh_adam(size_t num_params) {
  serialize::AdamState adam;
  serialize::AdamParamGroup group;
  for (size_t i = 0; i < num_params; ++i) group.params.push_back(static_cast<int64_t>(i));
  adam.param_groups.push_back(group);
  return adam;
}

const char* dtype_name(const torch::Tensor& t) {
  switch (t.scalar_type()) {
    case torch::kFloat32: return "float32";
    case torch::kFloat64: return "float64";
    case torch::kInt64: return "int64";
    case torch::kInt32: return "int32";
    case torch::kBool: return "bool";
    default: return "other";
  }
}

int run_export(const ExportOptions& options) {
  if (options.format != "simpl-ckpt" && options.format != "state-dict") {
    throw CommandError("--format: '" + options.format + "' is not simpl-ckpt or state-dict");
  }
  const Source source = read_source(options.checkpoint);
  const std::filesystem::path out = options.out;
  if (options.format == "simpl-ckpt") {
    if (const std::string why = reference_mismatch(source.model); !why.empty()) {
      throw CommandError(options.checkpoint + ": not the SIMPL reference's architecture (" + why +
                         "); the reference's code cannot load it: use --format state-dict");
    }
    serialize::ReferenceCheckpoint reference;
    reference.epoch = source.epoch;
    reference.state_dict = source.model;
    reference.opt_state = source.optimizer ? *source.optimizer : fresh_adam(source.model.size());
    if (Status status = serialize::save_reference_checkpoint(out, reference); !status) {
      throw CommandError(status.message());
    }
    std::printf("exported %s (epoch %lld, %zu tensors%s) -> %s (SIMPL reference checkpoint)\n",
                source.kind.c_str(), static_cast<long long>(source.epoch), source.model.size(),
                source.optimizer ? ", Adam state" : ", fresh Adam state", out.c_str());
    return 0;
  }
  if (Status status = serialize::save_state_dict_file(out, source.model); !status) {
    throw CommandError(status.message());
  }
  nlohmann::ordered_json side;
  side["format"] = "jointpred.state_dict";
  side["format_version"] = 1;
  side["source"] = options.checkpoint;
  auto sha = serialize::sha256_file_hex(options.checkpoint);
  if (sha) side["source_sha256"] = *sha;
  side["source_kind"] = source.kind;
  side["epoch"] = source.epoch;
  side["reference_simpl_architecture"] = reference_mismatch(source.model).empty();
  side["config"] = source.config_text;  // the run's configuration (YAML); empty for other inputs
  nlohmann::ordered_json params = nlohmann::ordered_json::array();
  for (const auto& [name, tensor] : source.model) {
    params.push_back(
        {{"name", name}, {"shape", tensor.sizes().vec()}, {"dtype", dtype_name(tensor)}});
  }
  side["tensors"] = params;
  std::filesystem::path json = out;
  json += ".json";
  if (Status status = write_file_atomic(json, side.dump(1) + "\n"); !status) {
    throw CommandError(status.message());
  }
  std::printf("exported %s (epoch %lld, %zu tensors) -> %s (state dict), %s (architecture)\n",
              source.kind.c_str(), static_cast<long long>(source.epoch), source.model.size(),
              out.c_str(), json.c_str());
  return 0;
}

}  // namespace

Command add_export_command(CLI::App& root) {
  auto o = std::make_shared<ExportOptions>();
  CLI::App* app = root.add_subcommand(
      "export", "write a model for Python: the SIMPL reference's checkpoint format, or a state dict");
  app->add_option("--checkpoint", o->checkpoint,
                  "jointpred checkpoint, SIMPL reference checkpoint or plain state dict")
      ->required();
  app->add_option("--format", o->format,
                  "simpl-ckpt (the reference's {epoch, state_dict, opt_state}; SIMPL only) or "
                  "state-dict (any model; FILE.json describes it)")
      ->required();
  app->add_option("--out", o->out, "output file")->required();
  return {app, [o] { return run_export(*o); }};
}

}  // namespace jp::cli
