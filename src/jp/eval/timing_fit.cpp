#include "jp/eval/timing_fit.h"

#include <cmath>
#include <string>

namespace jp::eval {

Expected<TimingFit> fit_timing(std::span<const TimingSample> samples) {
  const auto n = static_cast<int64_t>(samples.size());
  if (n < 3) return Error("timing fit: needs at least 3 scenes, got " + std::to_string(n));
  double ma = 0, ml = 0, mt = 0;
  for (const auto& s : samples) {
    if (!std::isfinite(s.ms) || !std::isfinite(s.num_actors) || !std::isfinite(s.num_lanes)) {
      return Error("timing fit: non-finite sample");
    }
    ma += s.num_actors;
    ml += s.num_lanes;
    mt += s.ms;
  }
  const double dn = static_cast<double>(n);
  ma /= dn;
  ml /= dn;
  mt /= dn;
  // Centred normal equations for (ga, gl): [Saa Sal; Sal Sll] g = [Sat; Slt].
  double saa = 0, sal = 0, sll = 0, sat = 0, slt = 0, stt = 0;
  for (const auto& s : samples) {
    const double a = s.num_actors - ma, l = s.num_lanes - ml, t = s.ms - mt;
    saa += a * a;
    sal += a * l;
    sll += l * l;
    sat += a * t;
    slt += l * t;
    stt += t * t;
  }
  const double det = saa * sll - sal * sal;
  const double scale = saa * sll;
  if (!(saa > 0 && sll > 0) || !(det > 1e-12 * scale)) {
    return Error("timing fit: the scenes' (N_a, N_l) are collinear or constant; vary the scenes");
  }
  TimingFit fit;
  fit.num_samples = n;
  fit.mean_ms = mt;
  fit.std_ms = std::sqrt(stt / (dn - 1.0));
  fit.ga = (sat * sll - slt * sal) / det;
  fit.gl = (slt * saa - sat * sal) / det;
  fit.g0 = mt - fit.ga * ma - fit.gl * ml;
  double ss_res = 0;
  for (const auto& s : samples) {
    const double r = s.ms - (fit.g0 + fit.ga * s.num_actors + fit.gl * s.num_lanes);
    ss_res += r * r;
  }
  fit.r2 = stt > 0 ? 1.0 - ss_res / stt : (ss_res == 0 ? 1.0 : 0.0);
  return fit;
}

}  // namespace jp::eval
