#include "jp/train/warm_start.h"

#include <torch/torch.h>

#include <set>
#include <unordered_map>

namespace jp::train {

using serialize::StateDict;

namespace {

std::string shape_text(c10::IntArrayRef sizes) {
  std::string out = "[";
  for (size_t i = 0; i < sizes.size(); ++i) out += (i ? ", " : "") + std::to_string(sizes[i]);
  return out + "]";
}

std::string first_names(const std::vector<std::string>& names, size_t limit = 5) {
  std::string out;
  for (size_t i = 0; i < names.size() && i < limit; ++i) out += (i ? ", " : "") + names[i];
  if (names.size() > limit) out += ", ... (" + std::to_string(names.size()) + " in all)";
  return out;
}

// The shared decoder tensor a per-mode head replicates: the name without its `heads.<k>.`
// segments and without the Anchor Point Transformer's `multi_mlp.` wrapper
// (pred_net.heads.3.reg.0.weight and pred_net.multi_mlp.heads.3.reg.0.weight -> pred_net.reg.0.weight);
// the name itself when it has no such segment.
std::string shared_decoder_name(const std::string& name) {
  std::string out;
  size_t i = 0;
  bool changed = false;
  while (i < name.size()) {
    const size_t end = name.find('.', i);
    const std::string part = name.substr(i, end == std::string::npos ? std::string::npos : end - i);
    const size_t next = end == std::string::npos ? name.size() : end + 1;
    if (part == "multi_mlp") {
      changed = true;
      i = next;
      continue;
    }
    if (part == "heads" && end != std::string::npos) {
      const size_t index_end = name.find('.', next);
      const std::string index = name.substr(next, index_end == std::string::npos
                                                      ? std::string::npos : index_end - next);
      if (index_end != std::string::npos && !index.empty() &&
          index.find_first_not_of("0123456789") == std::string::npos) {
        changed = true;
        i = index_end + 1;
        continue;
      }
    }
    out += (out.empty() ? "" : ".") + part;
    i = next;
  }
  return changed ? out : name;
}

}  // namespace

std::string WarmStartReport::summary() const {
  std::string out = "loaded " + std::to_string(loaded) + " of " + std::to_string(model_tensors) +
                    " tensors";
  if (replicated > 0) {
    out += " (" + std::to_string(replicated) + " of them per-mode heads copied from the shared "
           "decoder)";
  }
  out += ", " + std::to_string(fresh.size()) + " new";
  if (!fresh.empty()) out += " (" + first_names(fresh) + ")";
  out += ", " + std::to_string(ignored.size()) + " ignored";
  if (!ignored.empty()) out += " (" + first_names(ignored) + ")";
  return out;
}

Expected<WarmStartReport> apply_warm_start(torch::nn::Module& module, const StateDict& weights,
                                           bool partial, const std::string& source) {
  if (!partial) {
    JP_RETURN_IF_ERROR(serialize::load_state_dict(module, weights, source));
    WarmStartReport report;
    report.model_tensors = static_cast<int64_t>(serialize::module_state_dict(module).size());
    report.loaded = report.model_tensors;
    return report;
  }
  WarmStartReport report;
  std::unordered_map<std::string, const torch::Tensor*> by_name;
  std::set<std::string> used;
  for (const auto& [name, tensor] : weights) by_name.emplace(name, &tensor);
  torch::NoGradGuard no_grad;
  const StateDict targets = serialize::module_state_dict(module);
  report.model_tensors = static_cast<int64_t>(targets.size());
  for (const auto& [name, target] : targets) {
    const auto found = by_name.find(name);
    if (found == by_name.end()) {
      // A per-mode head (Multi-MLP, Anchor Point Transformer) starts as a copy of the shared
      // decoder it replicates (SIMPL's cls / reg MLPs), when the file has one of that shape.
      const std::string shared = shared_decoder_name(name);
      const auto copy = shared == name ? by_name.end() : by_name.find(shared);
      if (copy != by_name.end() && copy->second->sizes() == target.sizes()) {
        torch::Tensor view = target;
        view.copy_(copy->second->to(target.device(), target.scalar_type()));
        used.insert(shared);
        ++report.loaded;
        ++report.replicated;
      } else {
        report.fresh.push_back(name);
      }
      continue;
    }
    const torch::Tensor& source_tensor = *found->second;
    if (source_tensor.sizes() != target.sizes()) {
      report.fresh.push_back(name);
      report.ignored.push_back(name + " (file " + shape_text(source_tensor.sizes()) + ", model " +
                               shape_text(target.sizes()) + ")");
      used.insert(name);
      continue;
    }
    torch::Tensor view = target;  // shares the parameter's storage
    view.copy_(source_tensor.to(target.device(), target.scalar_type()));
    used.insert(name);
    ++report.loaded;
  }
  for (const auto& [name, tensor] : weights) {
    if (!used.count(name)) report.ignored.push_back(name);
  }
  if (report.loaded == 0) {
    return Error(source + ": --init-partial: no tensor of the file matches the model by name and "
                 "shape (" + std::to_string(weights.size()) + " in the file)");
  }
  return report;
}

}  // namespace jp::train
