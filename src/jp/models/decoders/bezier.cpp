#include "jp/models/decoders/bezier.h"

#include <cmath>
#include <vector>

#include "jp/core/check.h"

namespace jp::models {

namespace {

double binomial(int64_t n, int64_t k) {
  double value = 1.0;
  for (int64_t i = 1; i <= k; ++i) value = value * static_cast<double>(n - k + i) / static_cast<double>(i);
  return std::round(value);
}

}  // namespace

BezierBasis bezier_basis(int64_t order, int64_t steps) {
  JP_CHECK(order >= 1 && steps >= 2, "bezier_basis: order >= 1 and steps >= 2 required");
  std::vector<double> s(static_cast<size_t>(steps));
  const double step = 1.0 / static_cast<double>(steps - 1);
  for (int64_t k = 0; k < steps; ++k) s[static_cast<size_t>(k)] = static_cast<double>(k) * step;
  s.back() = 1.0;
  BezierBasis basis;
  basis.position = torch::empty({steps, order + 1}, torch::kFloat64);
  basis.derivative = torch::empty({steps, order}, torch::kFloat64);
  auto t = basis.position.accessor<double, 2>();
  auto tp = basis.derivative.accessor<double, 2>();
  for (int64_t k = 0; k < steps; ++k) {
    const double sk = s[static_cast<size_t>(k)];
    for (int64_t i = 0; i <= order; ++i) {
      t[k][i] = binomial(order, i) * std::pow(1.0 - sk, static_cast<double>(order - i)) *
                std::pow(sk, static_cast<double>(i));
    }
    for (int64_t i = 0; i < order; ++i) {
      tp[k][i] = static_cast<double>(order) * binomial(order - 1, i) *
                 std::pow(1.0 - sk, static_cast<double>(order - 1 - i)) *
                 std::pow(sk, static_cast<double>(i));
    }
  }
  return basis;
}

}  // namespace jp::models
