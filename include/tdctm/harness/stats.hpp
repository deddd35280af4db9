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

// Interval estimates over seeds and realizations, after Agarwal et al., "Deep reinforcement
// learning at the edge of the statistical precipice" (NeurIPS 2021), as their rliable library
// computes them.

// Interquartile mean: the mean of the values left when floor(n / 4) are cut from each end
// of the sorted values (scipy.stats.trim_mean(x, 0.25)). NaN for no value.
double iqm(std::vector<double> x);

// A percentile bootstrap interval of a statistic over strata (for example, one stratum per
// task holding its runs over the training seeds): each of `reps` resamples draws
// every stratum's values with replacement, to the stratum's own size, pools them and takes
// the statistic; the interval is the resamples' (1 - level) / 2 and (1 + level) / 2
// quantiles. Reproducible from `seed`. Empty strata are skipped; NaN bounds when none is
// left. Throws std::invalid_argument for reps < 1 or a level outside (0, 1).
Interval stratified_bootstrap(const std::vector<std::vector<double>>& strata,
                              double (*statistic)(std::vector<double>), int reps = 2000,
                              double level = 0.95, unsigned long long seed = 1);

// A two-level percentile bootstrap over realizations and training seeds: runs[i][s] is the
// value of realization i for seed s. Each of `reps` resamples draws the realizations with
// replacement and, within each drawn realization, its seeds with replacement (to its own
// count), pools the values and takes the statistic; the interval is the resamples' (1 - level)
// / 2 and (1 + level) / 2 quantiles. So both the realizations a comparison happened to meet
// and the seeds it happened to train enter the interval (one seed: the realizations alone).
// Reproducible from `seed`; NaN bounds when there is no value. Throws std::invalid_argument
// for reps < 1 or a level outside (0, 1).
Interval two_level_bootstrap(const std::vector<std::vector<double>>& runs,
                             double (*statistic)(std::vector<double>), int reps = 2000,
                             double level = 0.95, unsigned long long seed = 1);

// Probability of improvement of a over b where lower is better (mission times): the share
// of pairs (a_i, b_j) with a_i < b_j, ties counting one half (the Mann-Whitney U statistic
// over n_a n_b). NaN when either is empty.
double probability_of_improvement(const std::vector<double>& a, const std::vector<double>& b);
// The same within each task, then averaged over the tasks (Agarwal et al.): a[i] and b[i] hold
// the runs (seeds) of task i, here a realization, so that only runs that met the same
// realization are compared. Tasks where either has no run are skipped; NaN when none is left.
double probability_of_improvement_by_task(const std::vector<std::vector<double>>& a,
                                          const std::vector<std::vector<double>>& b);

}  // namespace tdctm::harness
