// Statistics of the comparison tables.
#pragma once
#include <vector>

namespace tdctm::harness {

struct Interval {
  double lo = 0, hi = 0;
};

// Wilson score interval for a binomial proportion (successes of n), at 95 % by default
// (z = 1.959963984540054). n = 0 gives [0, 1].
Interval wilson(int successes, int n, double z = 1.959963984540054);

// Mean and its Student-t confidence interval (two-sided, level 0.95 by default). Fewer than
// two values: the interval is the mean itself (n = 1) or NaN (n = 0).
struct MeanCi {
  double mean = 0;
  Interval ci;
  double sd = 0;
};
MeanCi mean_ci(const std::vector<double>& x, double level = 0.95);

// Quantile by linear interpolation between order statistics (type 7, as numpy's default).
double quantile(std::vector<double> x, double q);

// Student-t quantile: P(T <= t) = p with dof degrees of freedom.
double student_t_quantile(double p, double dof);

}  // namespace tdctm::harness
