#include "tdctm/harness/stats.hpp"

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "tdctm/util/rng.hpp"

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
  // Equal neighbours (also two +inf) need no interpolation, which would give inf - inf.
  if (x[hi] == x[lo] || h == static_cast<double>(lo)) return x[lo];
  return x[lo] + (h - lo) * (x[hi] - x[lo]);
}

double iqm(std::vector<double> x) {
  if (x.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(x.begin(), x.end());
  const size_t cut = x.size() / 4;
  double s = 0;
  for (size_t i = cut; i < x.size() - cut; ++i) s += x[i];
  return s / static_cast<double>(x.size() - 2 * cut);
}

namespace {
// The arguments every bootstrap takes: at least one resample, a level inside (0, 1).
void check_bootstrap(const char* name, int reps, double level) {
  if (reps < 1) throw std::invalid_argument(std::string(name) + ": reps = " + std::to_string(reps) + ", must be >= 1");
  if (!(level > 0 && level < 1))
    throw std::invalid_argument(std::string(name) + ": level = " + std::to_string(level) + ", allowed (0, 1)");
}
}  // namespace

Interval stratified_bootstrap(const std::vector<std::vector<double>>& strata,
                              double (*statistic)(std::vector<double>), int reps, double level,
                              unsigned long long seed) {
  check_bootstrap("stratified_bootstrap", reps, level);
  size_t total = 0;
  for (const auto& s : strata) total += s.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (total == 0) return {nan, nan};
  util::Rng rng(seed, 0xb0075742a9ULL);
  std::vector<double> pooled(total), stats(static_cast<size_t>(reps));
  for (int r = 0; r < reps; ++r) {
    size_t at = 0;
    for (const auto& s : strata)
      for (size_t i = 0; i < s.size(); ++i) pooled[at++] = s[rng.below(s.size())];
    stats[static_cast<size_t>(r)] = statistic(pooled);
  }
  return {quantile(stats, (1 - level) / 2), quantile(stats, (1 + level) / 2)};
}

Interval two_level_bootstrap(const std::vector<std::vector<double>>& runs,
                             double (*statistic)(std::vector<double>), int reps, double level,
                             unsigned long long seed) {
  check_bootstrap("two_level_bootstrap", reps, level);
  std::vector<const std::vector<double>*> kept;
  for (const auto& r : runs)
    if (!r.empty()) kept.push_back(&r);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (kept.empty()) return {nan, nan};
  util::Rng rng(seed, 0xb0075742aaULL);
  std::vector<double> pooled, stats(static_cast<size_t>(reps));
  for (int r = 0; r < reps; ++r) {
    pooled.clear();
    for (size_t i = 0; i < kept.size(); ++i) {
      const auto& real = *kept[rng.below(kept.size())];
      for (size_t s = 0; s < real.size(); ++s) pooled.push_back(real[rng.below(real.size())]);
    }
    stats[static_cast<size_t>(r)] = statistic(pooled);
  }
  return {quantile(stats, (1 - level) / 2), quantile(stats, (1 + level) / 2)};
}

double probability_of_improvement_by_task(const std::vector<std::vector<double>>& a,
                                          const std::vector<std::vector<double>>& b) {
  double sum = 0;
  int tasks = 0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
    if (a[i].empty() || b[i].empty()) continue;
    sum += probability_of_improvement(a[i], b[i]);
    ++tasks;
  }
  return tasks ? sum / tasks : std::numeric_limits<double>::quiet_NaN();
}

double probability_of_improvement(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.empty() || b.empty()) return std::numeric_limits<double>::quiet_NaN();
  double wins = 0;
  for (double x : a)
    for (double y : b) wins += x < y ? 1.0 : x == y ? 0.5 : 0.0;
  return wins / (static_cast<double>(a.size()) * static_cast<double>(b.size()));
}

}  // namespace tdctm::harness
