#include "tdctm/harness/stats.hpp"

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>

namespace tdctm::harness {

Interval wilson(int s, int n, double z) {
  if (n <= 0) return {0.0, 1.0};
  const double p = static_cast<double>(s) / n, z2 = z * z;
  const double den = 1 + z2 / n;
  const double centre = (p + z2 / (2 * n)) / den;
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4.0 * n * n)) / den;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

double student_t_quantile(double p, double dof) {
  return boost::math::quantile(boost::math::students_t(dof), p);
}

MeanCi mean_ci(const std::vector<double>& x, double level) {
  MeanCi r;
  const size_t n = x.size();
  if (n == 0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, {nan, nan}, nan};
  }
  double s = 0;
  for (double v : x) s += v;
  r.mean = s / n;
  if (n == 1) {
    r.ci = {r.mean, r.mean};
    return r;
  }
  double ss = 0;
  for (double v : x) ss += (v - r.mean) * (v - r.mean);
  r.sd = std::sqrt(ss / (n - 1));
  const double t = student_t_quantile(0.5 + level / 2, static_cast<double>(n - 1));
  const double half = t * r.sd / std::sqrt(static_cast<double>(n));
  r.ci = {r.mean - half, r.mean + half};
  return r;
}

double quantile(std::vector<double> x, double q) {
  if (x.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(x.begin(), x.end());
  const double h = (x.size() - 1) * q;
  const size_t lo = static_cast<size_t>(std::floor(h));
  const size_t hi = std::min(lo + 1, x.size() - 1);
  return x[lo] + (h - lo) * (x[hi] - x[lo]);
}

}  // namespace tdctm::harness
