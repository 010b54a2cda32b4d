#include "jp/train/adam_step.h"

#include <torch/autograd.h>
#include <torch/csrc/autograd/variable.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <type_traits>
#include <vector>

#include "jp/models/parallel.h"
#include "jp/train/optimizer_state.h"

namespace jp::train {

namespace {

// The update of elements [0, n), vectorised by the compiler in each clone (the file is compiled
// with -fno-math-errno: v >= 0, so the square root never sets errno).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#endif
void update(float* __restrict p, const float* __restrict g, float* __restrict m,
            float* __restrict v, int64_t n, float b1, float one_b1, float b2, float one_b2,
            float wd, float sqrt_c2, float eps, float neg_step) {
  for (int64_t i = 0; i < n; ++i) {
    const float gi = g[i] + wd * p[i];
    const float mi = m[i] * b1 + one_b1 * gi;
    const float vi = v[i] * b2 + one_b2 * (gi * gi);
    m[i] = mi;
    v[i] = vi;
    p[i] += neg_step * (mi / (std::sqrt(vi) / sqrt_c2 + eps));
  }
}

bool dense_cpu_float(const torch::Tensor& t) {
  return t.defined() && t.device().is_cpu() && t.scalar_type() == torch::kFloat &&
         t.layout() == torch::kStrided && t.is_contiguous();
}

}  // namespace

void adam_step(torch::optim::Adam& optimizer) {
  for (const auto& group : optimizer.param_groups()) {
    const auto& o = static_cast<const torch::optim::AdamOptions&>(group.options());
    if (o.amsgrad()) return (void)optimizer.step();
    for (const auto& p : group.params()) {
      if (p.grad().defined() && (!dense_cpu_float(p) || !dense_cpu_float(p.grad()))) {
        return (void)optimizer.step();
      }
    }
  }
  torch::NoGradGuard no_grad;
  using Map = std::remove_reference_t<decltype(optimizer.state())>;
  auto& states = optimizer.state();
  // First every parameter's state and constants, then one pass over all their elements together:
  // SIMPL's 240 parameters are mostly under 20,000 floats, too small to split one by one, so the
  // elements of all of them are split over torch's threads as one range. Each element's update
  // is the same whichever thread runs it: the result does not depend on the thread count.
  struct Job {
    float *p, *m, *v;
    const float* g;
    int64_t begin, n;  // the parameter's elements in the joint range
    float b1, one_b1, b2, one_b2, wd, sqrt_c2, eps, neg_step;
  };
  std::vector<Job> jobs;
  std::vector<torch::Tensor> touched;
  int64_t total = 0;
  for (auto& group : optimizer.param_groups()) {
    const auto& o = static_cast<const torch::optim::AdamOptions&>(group.options());
    for (auto& p : group.params()) {
      if (!p.grad().defined()) continue;
      auto key = optimizer_state_key<Map>(p);
      auto it = states.find(key);
      if (it == states.end()) {
        auto fresh = std::make_unique<torch::optim::AdamParamState>();
        fresh->step(0);
        fresh->exp_avg(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        fresh->exp_avg_sq(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        it = states.insert_or_assign(key, std::move(fresh)).first;
      }
      auto& state = static_cast<torch::optim::AdamParamState&>(*it->second);
      state.step(state.step() + 1);
      const double beta1 = std::get<0>(o.betas());
      const double beta2 = std::get<1>(o.betas());
      const double correction1 = 1 - std::pow(beta1, static_cast<double>(state.step()));
      const double correction2 = 1 - std::pow(beta2, static_cast<double>(state.step()));
      // Adam::step() in single precision, operation by operation:
      //   grad += wd * p; m = m * b1 + (1 - b1) grad; v = v * b2 + (1 - b2) grad^2;
      //   p += -(lr / c1) * m / (sqrt(v) / sqrt(c2) + eps).
      Job job;
      job.p = p.data_ptr<float>();
      job.g = p.grad().data_ptr<float>();
      job.m = state.exp_avg().data_ptr<float>();
      job.v = state.exp_avg_sq().data_ptr<float>();
      job.begin = total;
      job.n = p.numel();
      job.b1 = static_cast<float>(beta1);
      job.b2 = static_cast<float>(beta2);
      job.one_b1 = static_cast<float>(1 - beta1);
      job.one_b2 = static_cast<float>(1 - beta2);
      job.wd = static_cast<float>(o.weight_decay());
      job.sqrt_c2 = static_cast<float>(std::sqrt(correction2));
      job.eps = static_cast<float>(o.eps());
      job.neg_step = static_cast<float>(-(o.lr() / correction1));
      total += job.n;
      jobs.push_back(job);
      touched.insert(touched.end(), {p, state.exp_avg(), state.exp_avg_sq()});
    }
  }
  jp::models::parallel_chunks(0, total, 1 << 14, [&](int64_t begin, int64_t end) {
    // The first job that ends after `begin`, then each job's part of [begin, end).
    auto job = std::upper_bound(jobs.begin(), jobs.end(), begin,
                                [](int64_t e, const Job& j) { return e < j.begin + j.n; });
    for (; job != jobs.end() && job->begin < end; ++job) {
      const int64_t from = std::max(begin, job->begin) - job->begin;
      const int64_t to = std::min(end, job->begin + job->n) - job->begin;
      update(job->p + from, job->g + from, job->m + from, job->v + from, to - from, job->b1,
             job->one_b1, job->b2, job->one_b2, job->wd, job->sqrt_c2, job->eps, job->neg_step);
    }
  });
  // In-place changes through data pointers: bump the version counters, which packed weights
  // (layers/packed_linear.h) check.
  for (auto& t : touched) torch::autograd::impl::bump_version(t);
}

}  // namespace jp::train
