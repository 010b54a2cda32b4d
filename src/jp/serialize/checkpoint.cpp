#include "jp/serialize/checkpoint.h"

#include <set>
#include <sstream>
#include <unordered_map>

#include "jp/serialize/format/torch_archive.h"
#include "jp/serialize/tensor_value.h"

namespace jp::serialize {

namespace {

using pickle::Value;
using pickle::ValuePtr;
using Kind = pickle::Value::Kind;

std::string shape_string(c10::IntArrayRef sizes) {
  std::ostringstream out;
  out << "[";
  for (size_t d = 0; d < sizes.size(); ++d) out << (d ? ", " : "") << sizes[d];
  out << "]";
  return out.str();
}

// "a, b, c" with at most `limit` names.
std::string join_names(const std::vector<std::string>& names, size_t limit = 12) {
  std::string out;
  for (size_t idx = 0; idx < names.size() && idx < limit; ++idx) {
    if (idx) out += ", ";
    out += names[idx];
  }
  if (names.size() > limit) out += ", ... (" + std::to_string(names.size() - limit) + " more)";
  return out;
}

Expected<double> as_number(const Value* v, const std::string& what) {
  if (v != nullptr && v->is(Kind::kFloat)) return v->float_value;
  if (v != nullptr && v->is(Kind::kInt)) return static_cast<double>(v->int_value);
  return Error{what + " is missing or not a number"};
}

Expected<bool> as_bool(const Value* v, const std::string& what) {
  if (v != nullptr && v->is(Kind::kBool)) return v->bool_value;
  return Error{what + " is missing or not a bool"};
}

Expected<StateDict> to_state_dict(const Value& v, const std::string& where) {
  if (!v.is(Kind::kDict)) return Error{where + " is a " + v.kind_name() + ", expected a dict"};
  StateDict out;
  for (const auto& [key, value] : v.entries) {
    if (!key->is(Kind::kString)) return Error{where + " has a non-string key"};
    if (!value->is(Kind::kTensor)) {
      return Error{where + "['" + key->string_value + "'] is a " + value->kind_name() +
                   ", expected a tensor"};
    }
    out.emplace_back(key->string_value, to_tensor(*value));
  }
  return out;
}

ValuePtr from_state_dict(const StateDict& state) {
  auto dict = Value::dict(/*ordered=*/true);
  for (const auto& [name, tensor] : state) dict->set(name, tensor_value(tensor));
  return dict;
}

Expected<AdamState> to_adam_state(const Value& v, const std::string& where) {
  if (!v.is(Kind::kDict)) return Error{where + " is not a dict"};
  const Value* groups = v.find("param_groups");
  const Value* state = v.find("state");
  if (groups == nullptr || !groups->is(Kind::kList)) return Error{where + ": no param_groups list"};
  if (state == nullptr || !state->is(Kind::kDict)) return Error{where + ": no state dict"};
  AdamState out;
  for (size_t g = 0; g < groups->items.size(); ++g) {
    const Value& group = *groups->items[g];
    const std::string gw = where + ".param_groups[" + std::to_string(g) + "]";
    if (!group.is(Kind::kDict)) return Error{gw + " is not a dict"};
    AdamParamGroup pg;
    JP_ASSIGN_OR_RETURN(pg.lr, as_number(group.find("lr"), gw + ".lr"));
    JP_ASSIGN_OR_RETURN(pg.eps, as_number(group.find("eps"), gw + ".eps"));
    JP_ASSIGN_OR_RETURN(pg.weight_decay, as_number(group.find("weight_decay"), gw + ".weight_decay"));
    JP_ASSIGN_OR_RETURN(pg.amsgrad, as_bool(group.find("amsgrad"), gw + ".amsgrad"));
    const Value* betas = group.find("betas");
    if (betas == nullptr || !(betas->is(Kind::kTuple) || betas->is(Kind::kList)) ||
        betas->items.size() != 2) {
      return Error{gw + ".betas is not a pair"};
    }
    JP_ASSIGN_OR_RETURN(pg.beta1, as_number(betas->items[0].get(), gw + ".betas[0]"));
    JP_ASSIGN_OR_RETURN(pg.beta2, as_number(betas->items[1].get(), gw + ".betas[1]"));
    if (const Value* maximize = group.find("maximize")) {
      JP_ASSIGN_OR_RETURN(bool value, as_bool(maximize, gw + ".maximize"));
      if (value) return Error{gw + ": maximize=True is not supported"};
    }
    if (const Value* initial = group.find("initial_lr")) {
      JP_ASSIGN_OR_RETURN(double value, as_number(initial, gw + ".initial_lr"));
      pg.initial_lr = value;
    }
    const Value* params = group.find("params");
    if (params == nullptr || !params->is(Kind::kList)) return Error{gw + ".params is not a list"};
    for (const auto& p : params->items) {
      if (!p->is(Kind::kInt)) return Error{gw + ".params holds a non-int"};
      pg.params.push_back(p->int_value);
    }
    out.param_groups.push_back(std::move(pg));
  }
  for (const auto& [key, value] : state->entries) {
    if (!key->is(Kind::kInt)) return Error{where + ".state has a non-int key"};
    const std::string sw = where + ".state[" + std::to_string(key->int_value) + "]";
    if (!value->is(Kind::kDict)) return Error{sw + " is not a dict"};
    AdamParamState ps;
    const Value* step = value->find("step");
    if (step != nullptr && step->is(Kind::kTensor) && to_tensor(*step).numel() == 1) {
      ps.step = static_cast<int64_t>(to_tensor(*step).item<double>());
    } else {
      JP_ASSIGN_OR_RETURN(double s, as_number(step, sw + ".step"));
      ps.step = static_cast<int64_t>(s);
    }
    auto tensor = [&](const char* name, bool required) -> Expected<torch::Tensor> {
      const Value* t = value->find(name);
      if (t == nullptr && !required) return torch::Tensor();
      if (t == nullptr || !t->is(Kind::kTensor)) {
        return Error{sw + "." + name + " is missing or not a tensor"};
      }
      return to_tensor(*t);
    };
    JP_ASSIGN_OR_RETURN(ps.exp_avg, tensor("exp_avg", true));
    JP_ASSIGN_OR_RETURN(ps.exp_avg_sq, tensor("exp_avg_sq", true));
    JP_ASSIGN_OR_RETURN(ps.max_exp_avg_sq, tensor("max_exp_avg_sq", false));
    out.state[key->int_value] = std::move(ps);
  }
  return out;
}

ValuePtr from_adam_state(const AdamState& adam) {
  auto root = Value::dict();
  auto state = Value::dict();
  for (const auto& [idx, ps] : adam.state) {
    auto entry = Value::dict();
    // torch >= 1.12 keeps `step` as a float tensor.
    entry->set("step", tensor_value(torch::tensor(static_cast<double>(ps.step), torch::kFloat32)));
    entry->set("exp_avg", tensor_value(ps.exp_avg));
    entry->set("exp_avg_sq", tensor_value(ps.exp_avg_sq));
    if (ps.max_exp_avg_sq.defined()) {
      entry->set("max_exp_avg_sq", tensor_value(ps.max_exp_avg_sq));
    }
    state->entries.emplace_back(Value::integer(idx), entry);
  }
  auto groups = Value::list({});
  for (const auto& pg : adam.param_groups) {
    auto group = Value::dict();
    group->set("lr", Value::real(pg.lr));
    group->set("betas", Value::tuple({Value::real(pg.beta1), Value::real(pg.beta2)}));
    group->set("eps", Value::real(pg.eps));
    group->set("weight_decay", Value::real(pg.weight_decay));
    group->set("amsgrad", Value::boolean(pg.amsgrad));
    group->set("maximize", Value::boolean(false));
    if (pg.initial_lr) group->set("initial_lr", Value::real(*pg.initial_lr));
    auto params = Value::list({});
    for (int64_t p : pg.params) params->items.push_back(Value::integer(p));
    group->set("params", params);
    groups->items.push_back(group);
  }
  root->set("state", state);
  root->set("param_groups", groups);
  return root;
}

}  // namespace

Expected<ReferenceCheckpoint> read_reference_checkpoint(const std::filesystem::path& path) {
  JP_ASSIGN_OR_RETURN(ValuePtr root, read_torch_archive(path));
  const std::string name = path.string();
  if (!root->is(Kind::kDict)) return Error{name + ": top level is not a dict"};
  const Value* epoch = root->find("epoch");
  const Value* state_dict = root->find("state_dict");
  const Value* opt_state = root->find("opt_state");
  if (epoch == nullptr || !epoch->is(Kind::kInt) || state_dict == nullptr || opt_state == nullptr) {
    return Error{name + ": not a SIMPL reference checkpoint (needs epoch, state_dict, opt_state)"};
  }
  ReferenceCheckpoint out;
  out.epoch = epoch->int_value;
  JP_ASSIGN_OR_RETURN(out.state_dict, to_state_dict(*state_dict, name + ": state_dict"));
  JP_ASSIGN_OR_RETURN(out.opt_state, to_adam_state(*opt_state, name + ": opt_state"));
  return out;
}

Expected<StateDict> read_state_dict_file(const std::filesystem::path& path) {
  JP_ASSIGN_OR_RETURN(ValuePtr root, read_torch_archive(path));
  const std::string name = path.string();
  if (!root->is(Kind::kDict)) return Error{name + ": top level is not a dict"};
  if (const Value* state_dict = root->find("state_dict")) {
    return to_state_dict(*state_dict, name + ": state_dict");
  }
  if (const Value* model = root->find("model"); model != nullptr && root->find("format")) {
    return to_state_dict(*model, name + ": model");
  }
  return to_state_dict(*root, name);
}

StateDict module_state_dict(const torch::nn::Module& module) {
  StateDict out;
  for (const auto& item : module.named_parameters(/*recurse=*/true)) {
    out.emplace_back(item.key(), item.value());
  }
  for (const auto& item : module.named_buffers(/*recurse=*/true)) {
    out.emplace_back(item.key(), item.value());
  }
  return out;
}

Status load_state_dict(torch::nn::Module& module, const StateDict& state,
                       const std::string& source) {
  std::unordered_map<std::string, torch::Tensor> targets;
  std::vector<std::string> order;
  for (auto& [name, tensor] : module_state_dict(module)) {
    targets.emplace(name, tensor);
    order.push_back(name);
  }
  std::set<std::string> seen;
  std::vector<std::string> unexpected;
  std::vector<std::string> mismatched;
  std::vector<std::string> duplicates;
  for (const auto& [name, tensor] : state) {
    if (!seen.insert(name).second) {
      duplicates.push_back(name);
      continue;
    }
    auto it = targets.find(name);
    if (it == targets.end()) {
      unexpected.push_back(name);
    } else if (it->second.sizes() != tensor.sizes()) {
      mismatched.push_back(name + " (file " + shape_string(tensor.sizes()) + ", model " +
                           shape_string(it->second.sizes()) + ")");
    }
  }
  std::vector<std::string> missing;
  for (const auto& name : order) {
    if (!seen.count(name)) missing.push_back(name);
  }
  if (!missing.empty() || !unexpected.empty() || !mismatched.empty() || !duplicates.empty()) {
    std::string message = source + ":";
    std::string sep = " ";
    if (!missing.empty()) {
      message += sep + "missing keys: " + join_names(missing);
      sep = "; ";
    }
    if (!unexpected.empty()) {
      message += sep + "unexpected keys: " + join_names(unexpected);
      sep = "; ";
    }
    if (!mismatched.empty()) {
      message += sep + "shape mismatch: " + join_names(mismatched);
      sep = "; ";
    }
    if (!duplicates.empty()) message += sep + "duplicate keys: " + join_names(duplicates);
    return Status::error(message);
  }
  torch::NoGradGuard no_grad;
  for (const auto& [name, tensor] : state) targets.at(name).copy_(tensor);
  return Status::ok();
}

Status load_reference_checkpoint(const std::filesystem::path& path, torch::nn::Module& module) {
  JP_ASSIGN_OR_RETURN(ReferenceCheckpoint checkpoint, read_reference_checkpoint(path));
  return load_state_dict(module, checkpoint.state_dict, path.string());
}

Status save_reference_checkpoint(const std::filesystem::path& path,
                                 const ReferenceCheckpoint& checkpoint) {
  auto root = Value::dict();
  root->set("epoch", Value::integer(checkpoint.epoch));
  root->set("state_dict", from_state_dict(checkpoint.state_dict));
  root->set("opt_state", from_adam_state(checkpoint.opt_state));
  return write_torch_archive(path, *root);
}

Status save_state_dict_file(const std::filesystem::path& path, const StateDict& state) {
  return write_torch_archive(path, *from_state_dict(state));
}

Status save_checkpoint(const std::filesystem::path& path, const TrainingCheckpoint& checkpoint) {
  auto root = Value::dict();
  root->set("format", Value::string(kCheckpointFormat));
  root->set("format_version", Value::integer(kCheckpointVersion));
  root->set("epoch", Value::integer(checkpoint.epoch));
  root->set("config", Value::string(checkpoint.config_text));
  root->set("model", from_state_dict(checkpoint.model));
  root->set("optimizer", from_adam_state(checkpoint.optimizer));
  auto schedule = Value::dict();
  schedule->set("name", Value::string(checkpoint.lr_schedule.name));
  schedule->set("last_epoch", Value::integer(checkpoint.lr_schedule.last_epoch));
  auto last_lr = Value::list({});
  for (double lr : checkpoint.lr_schedule.last_lr) last_lr->items.push_back(Value::real(lr));
  schedule->set("last_lr", last_lr);
  root->set("lr_schedule", schedule);
  return write_torch_archive(path, *root);
}

Expected<TrainingCheckpoint> load_checkpoint(const std::filesystem::path& path) {
  JP_ASSIGN_OR_RETURN(ValuePtr root, read_torch_archive(path));
  const std::string name = path.string();
  const Value* format = root->is(Kind::kDict) ? root->find("format") : nullptr;
  if (format == nullptr || !format->is(Kind::kString) ||
      format->string_value != kCheckpointFormat) {
    return Error{name + ": not a jointpred checkpoint (no format tag '" +
                 std::string(kCheckpointFormat) + "')"};
  }
  const Value* version = root->find("format_version");
  if (version == nullptr || !version->is(Kind::kInt) || version->int_value != kCheckpointVersion) {
    return Error{name + ": unsupported checkpoint format version"};
  }
  TrainingCheckpoint out;
  const Value* epoch = root->find("epoch");
  const Value* config = root->find("config");
  const Value* model = root->find("model");
  const Value* optimizer = root->find("optimizer");
  const Value* schedule = root->find("lr_schedule");
  if (epoch == nullptr || !epoch->is(Kind::kInt) || config == nullptr ||
      !config->is(Kind::kString) || model == nullptr || optimizer == nullptr ||
      schedule == nullptr || !schedule->is(Kind::kDict)) {
    return Error{name + ": checkpoint lacks epoch/config/model/optimizer/lr_schedule"};
  }
  out.epoch = epoch->int_value;
  out.config_text = config->string_value;
  JP_ASSIGN_OR_RETURN(out.model, to_state_dict(*model, name + ": model"));
  JP_ASSIGN_OR_RETURN(out.optimizer, to_adam_state(*optimizer, name + ": optimizer"));
  const Value* sname = schedule->find("name");
  const Value* last_epoch = schedule->find("last_epoch");
  const Value* last_lr = schedule->find("last_lr");
  if (sname == nullptr || !sname->is(Kind::kString) || last_epoch == nullptr ||
      !last_epoch->is(Kind::kInt) || last_lr == nullptr || !last_lr->is(Kind::kList)) {
    return Error{name + ": malformed lr_schedule"};
  }
  out.lr_schedule.name = sname->string_value;
  out.lr_schedule.last_epoch = last_epoch->int_value;
  for (const auto& lr : last_lr->items) {
    JP_ASSIGN_OR_RETURN(double value, as_number(lr.get(), name + ": lr_schedule.last_lr"));
    out.lr_schedule.last_lr.push_back(value);
  }
  return out;
}

Expected<StateDict> read_model_weights(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return Error(path.string() + ": no such file");
  auto ours = load_checkpoint(path);
  if (ours) return std::move(ours->model);
  auto state = read_state_dict_file(path);
  if (state) return state;
  return Error(path.string() + ": neither a jointpred checkpoint (" + ours.error() +
               ") nor a SIMPL / plain state dict (" + state.error() + ")");
}

}  // namespace jp::serialize
