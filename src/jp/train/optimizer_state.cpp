#include "jp/train/optimizer_state.h"

#include <memory>
#include <sstream>
#include <type_traits>
#include <unordered_map>
#include <vector>

namespace jp::train {

namespace {

std::string shape_string(c10::IntArrayRef sizes) {
  std::ostringstream out;
  out << "[";
  for (size_t d = 0; d < sizes.size(); ++d) out << (d ? ", " : "") << sizes[d];
  out << "]";
  return out.str();
}

}  // namespace

serialize::AdamState export_adam_state(const torch::optim::Adam& optimizer) {
  serialize::AdamState out;
  const auto& states = optimizer.state();
  using Map = std::decay_t<decltype(states)>;
  int64_t index = 0;
  for (const auto& group : optimizer.param_groups()) {
    const auto& options = static_cast<const torch::optim::AdamOptions&>(group.options());
    serialize::AdamParamGroup pg;
    pg.lr = options.lr();
    pg.beta1 = std::get<0>(options.betas());
    pg.beta2 = std::get<1>(options.betas());
    pg.eps = options.eps();
    pg.weight_decay = options.weight_decay();
    pg.amsgrad = options.amsgrad();
    for (const auto& param : group.params()) {
      pg.params.push_back(index);
      auto it = states.find(optimizer_state_key<Map>(param));
      if (it != states.end()) {
        const auto& s = static_cast<const torch::optim::AdamParamState&>(*it->second);
        serialize::AdamParamState ps;
        ps.step = s.step();
        ps.exp_avg = s.exp_avg().detach().clone();
        ps.exp_avg_sq = s.exp_avg_sq().detach().clone();
        if (s.max_exp_avg_sq().defined()) ps.max_exp_avg_sq = s.max_exp_avg_sq().detach().clone();
        out.state[index] = std::move(ps);
      }
      ++index;
    }
    out.param_groups.push_back(std::move(pg));
  }
  return out;
}

Status import_adam_state(const serialize::AdamState& state, torch::optim::Adam& optimizer,
                         const std::string& source) {
  auto& groups = optimizer.param_groups();
  if (groups.size() != state.param_groups.size()) {
    return Status::error(source + ": optimizer has " + std::to_string(groups.size()) +
                         " parameter groups, the file " +
                         std::to_string(state.param_groups.size()));
  }
  // Index -> parameter, checking that the file's groups list the same number of parameters.
  std::vector<torch::Tensor> params;
  for (size_t g = 0; g < groups.size(); ++g) {
    if (groups[g].params().size() != state.param_groups[g].params.size()) {
      return Status::error(source + ": parameter group " + std::to_string(g) + " has " +
                           std::to_string(groups[g].params().size()) +
                           " parameters in the optimizer, " +
                           std::to_string(state.param_groups[g].params.size()) + " in the file");
    }
    for (const auto& p : groups[g].params()) params.push_back(p);
  }
  std::vector<int64_t> file_index;  // file parameter index -> position
  for (const auto& pg : state.param_groups) {
    for (int64_t idx : pg.params) file_index.push_back(idx);
  }
  std::unordered_map<int64_t, size_t> position;
  for (size_t pos = 0; pos < file_index.size(); ++pos) {
    if (!position.emplace(file_index[pos], pos).second) {
      return Status::error(source + ": parameter index " + std::to_string(file_index[pos]) +
                           " listed twice");
    }
  }
  for (const auto& [idx, ps] : state.state) {
    auto it = position.find(idx);
    if (it == position.end()) {
      return Status::error(source + ": state for unknown parameter index " + std::to_string(idx));
    }
    const auto& param = params[it->second];
    auto check = [&](const torch::Tensor& t, const char* name) -> Status {
      if (t.defined() && t.sizes() != param.sizes()) {
        return Status::error(source + ": state[" + std::to_string(idx) + "]." + name + " is " +
                             shape_string(t.sizes()) + ", parameter is " +
                             shape_string(param.sizes()));
      }
      return Status::ok();
    };
    JP_RETURN_IF_ERROR(check(ps.exp_avg, "exp_avg"));
    JP_RETURN_IF_ERROR(check(ps.exp_avg_sq, "exp_avg_sq"));
    JP_RETURN_IF_ERROR(check(ps.max_exp_avg_sq, "max_exp_avg_sq"));
    if (!ps.exp_avg.defined() || !ps.exp_avg_sq.defined()) {
      return Status::error(source + ": state[" + std::to_string(idx) + "] lacks exp_avg(_sq)");
    }
  }
  // Everything checked: apply.
  for (size_t g = 0; g < groups.size(); ++g) {
    auto& options = static_cast<torch::optim::AdamOptions&>(groups[g].options());
    const auto& pg = state.param_groups[g];
    options.lr(pg.lr).betas({pg.beta1, pg.beta2}).eps(pg.eps).weight_decay(pg.weight_decay).amsgrad(
        pg.amsgrad);
  }
  auto& states = optimizer.state();
  using Map = std::decay_t<decltype(states)>;
  for (const auto& param : params) states.erase(optimizer_state_key<Map>(param));
  for (const auto& [idx, ps] : state.state) {
    const auto& param = params[position.at(idx)];
    auto st = std::make_unique<torch::optim::AdamParamState>();
    st->step(ps.step);
    st->exp_avg(ps.exp_avg.detach().to(param.options()).clone());
    st->exp_avg_sq(ps.exp_avg_sq.detach().to(param.options()).clone());
    if (ps.max_exp_avg_sq.defined()) {
      st->max_exp_avg_sq(ps.max_exp_avg_sq.detach().to(param.options()).clone());
    } else if (state.param_groups.front().amsgrad) {
      st->max_exp_avg_sq(torch::zeros_like(param));
    }
    states[optimizer_state_key<Map>(param)] = std::move(st);
  }
  return Status::ok();
}

Status load_reference_checkpoint(const std::filesystem::path& path, torch::nn::Module& module,
                                 torch::optim::Adam& optimizer) {
  JP_ASSIGN_OR_RETURN(serialize::ReferenceCheckpoint checkpoint,
                      serialize::read_reference_checkpoint(path));
  JP_RETURN_IF_ERROR(serialize::load_state_dict(module, checkpoint.state_dict, path.string()));
  return import_adam_state(checkpoint.opt_state, optimizer, path.string());
}

}  // namespace jp::train
