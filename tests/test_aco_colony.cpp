#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "aco/colony.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm::aco {
namespace {

using plan::CostMatrix;
constexpr double kTol = 1e-9;

CostMatrix random_points(util::Rng& rng, int n) {
  auto draw = [&] {
    return plan::Point3{rng.uniform(0, 1000), rng.uniform(0, 1000), rng.uniform(75, 125)};
  };
  const plan::Point3 start = draw();
  std::vector<plan::Point3> pts;
  for (int i = 0; i < n; ++i) pts.push_back(draw());
  return CostMatrix::from_points(start, pts);
}

double brute_force(const CostMatrix& c) {
  std::vector<int> p(c.num_points());
  std::iota(p.begin(), p.end(), 0);
  double best = std::numeric_limits<double>::infinity();
  do {
    best = std::min(best, plan::open_path_cost(c, p));
  } while (std::next_permutation(p.begin(), p.end()));
  return best;
}

void expect_consistent(const CostMatrix& c, const ColonyResult& r) {
  ASSERT_TRUE(plan::is_permutation_of(r.order, c.num_points()));
  EXPECT_NEAR(r.cost, plan::open_path_cost(c, r.order), kTol);
  ASSERT_FALSE(r.progress.empty());
  EXPECT_EQ(r.progress.front().iteration, 0);
  EXPECT_EQ(r.progress.back().iteration, r.iterations);
  EXPECT_NEAR(r.progress.back().best_cost, r.cost, kTol);
  for (std::size_t k = 1; k < r.progress.size(); ++k) {
    EXPECT_LE(r.progress[k].best_cost, r.progress[k - 1].best_cost);
    EXPECT_GT(r.progress[k].iteration, r.progress[k - 1].iteration);
    EXPECT_GE(r.progress[k].elapsed_s, r.progress[k - 1].elapsed_s);
  }
  EXPECT_LE(r.cost, plan::open_path_cost(c, plan::nearest_neighbour_order(c)) + kTol);
}

// Counts the instances (n = 3..8, ten of each) on which the colony reaches the brute-force
// optimum; every run must also be valid and within max_gap of it.
int optimal_runs(ColonyOptions opt, std::uint64_t instance_seed, double max_gap) {
  util::Rng rng(instance_seed);
  int optimal = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 3 + trial % 6;
    const CostMatrix c = random_points(rng, n);
    opt.seed = trial;
    const ColonyResult r = solve_colony(c, opt);
    expect_consistent(c, r);
    EXPECT_EQ(r.status, ColonyStatus::kCompleted);
    EXPECT_EQ(r.iterations, opt.iterations);
    const double best = brute_force(c);
    EXPECT_LE(r.cost, best * (1.0 + max_gap)) << "trial " << trial << " n " << n;
    if (r.cost <= best + kTol) ++optimal;
  }
  return optimal;
}

// With the fixed start, some instances are deceptive for greedy construction: the optimum
// first flies to a far point, an edge that eta^beta (beta = 3) and the exploitation rule
// (q0 = 0.9) make very unlikely. Measured on 1800 instances: the defaults reach the optimum on
// 93-100 % of them (by n), q0 = 0.5 on 99.6 %.
TEST(Colony, AcsFindsTheBruteForceOptimumOnSmallInstances) {
  EXPECT_GE(optimal_runs(ColonyOptions{}, 21, 0.10), 54);
  ColonyOptions explore;
  explore.q0 = 0.5;
  EXPECT_GE(optimal_runs(explore, 21, 0.05), 58);
}

TEST(Colony, MmasFindsTheBruteForceOptimumOnSmallInstances) {
  ColonyOptions opt;
  opt.variant = "mmas";
  opt.rho = 0.02;
  EXPECT_GE(optimal_runs(opt, 22, 0.05), 57);
}

TEST(Colony, DeterministicForASeed) {
  util::Rng rng(23);
  const CostMatrix c = random_points(rng, 60);
  ColonyOptions opt;
  opt.iterations = 30;
  for (const char* variant : {"acs", "mmas"}) {
    opt.variant = variant;
    opt.seed = 3;
    const ColonyResult a = solve_colony(c, opt);
    const ColonyResult b = solve_colony(c, opt);
    EXPECT_EQ(a.order, b.order);
    EXPECT_EQ(a.cost, b.cost);
    ASSERT_EQ(a.progress.size(), b.progress.size());
    for (std::size_t k = 0; k < a.progress.size(); ++k) {
      EXPECT_EQ(a.progress[k].iteration, b.progress[k].iteration);
      EXPECT_EQ(a.progress[k].best_cost, b.progress[k].best_cost);
    }
    // Different seeds explore differently: on 60 points some of 4 runs end elsewhere.
    int distinct = 0;
    for (std::uint64_t seed = 4; seed < 8; ++seed) {
      opt.seed = seed;
      if (solve_colony(c, opt).order != a.order) ++distinct;
    }
    EXPECT_GT(distinct, 0) << variant;
  }
}

TEST(Colony, BetaZeroWorks) {
  util::Rng rng(24);
  int optimal = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const int n = 3 + trial % 5;  // 3..7
    const CostMatrix c = random_points(rng, n);
    ColonyOptions opt;
    opt.beta = 0.0;
    opt.seed = trial;
    const ColonyResult r = solve_colony(c, opt);
    expect_consistent(c, r);
    if (r.cost <= brute_force(c) + kTol) ++optimal;
  }
  EXPECT_GE(optimal, 9);
  // And on a larger instance it still returns a valid tour no worse than nearest neighbour.
  const CostMatrix c = random_points(rng, 40);
  ColonyOptions opt;
  opt.beta = 0.0;
  opt.iterations = 50;
  expect_consistent(c, solve_colony(c, opt));
}

TEST(Colony, LocalSearchOptionImprovesTheIterationBest) {
  util::Rng rng(25);
  const CostMatrix c = random_points(rng, 50);
  ColonyOptions opt;
  opt.iterations = 20;
  opt.local_search = true;
  const ColonyResult r = solve_colony(c, opt);
  expect_consistent(c, r);
  // A 2-opt local optimum: no reversal improves the result.
  std::vector<int> order = r.order;
  const plan::LocalSearchResult ls = plan::local_search(c, order, opt.local_search_options);
  EXPECT_EQ(ls.moves, 0);
}

TEST(Colony, ValidateRejectsOutOfRangeOptions) {
  EXPECT_EQ(ColonyOptions{}.validate(), "");
  auto message = [](auto change) {
    ColonyOptions o;
    change(o);
    return o.validate();
  };
  EXPECT_NE(message([](ColonyOptions& o) { o.ants = 0; }).find("ants = 0"), std::string::npos);
  EXPECT_NE(message([](ColonyOptions& o) { o.rho = 0.0; }).find("rho = 0"), std::string::npos);
  EXPECT_NE(message([](ColonyOptions& o) { o.rho = 1.5; }).find("(0, 1]"), std::string::npos);
  EXPECT_EQ(message([](ColonyOptions& o) { o.rho = 1.0; }), "");
  EXPECT_NE(message([](ColonyOptions& o) { o.q0 = -0.1; }).find("q0 = -0.1"), std::string::npos);
  EXPECT_NE(message([](ColonyOptions& o) { o.q0 = 1.1; }).find("[0, 1]"), std::string::npos);
  EXPECT_EQ(message([](ColonyOptions& o) { o.q0 = 0.0; }), "");
  EXPECT_EQ(message([](ColonyOptions& o) { o.q0 = 1.0; }), "");
  EXPECT_NE(message([](ColonyOptions& o) { o.beta = -1; }).find("beta"), std::string::npos);
  EXPECT_NE(message([](ColonyOptions& o) { o.variant = "as"; }).find("variant"), std::string::npos);
  EXPECT_NE(message([](ColonyOptions& o) { o.candidates = 0; }).find("candidates"),
            std::string::npos);

  util::Rng rng(26);
  ColonyOptions bad;
  bad.ants = 0;
  EXPECT_THROW(solve_colony(random_points(rng, 5), bad), std::invalid_argument);
}

TEST(Colony, ShouldStopEndsTheRunEarly) {
  util::Rng rng(27);
  const CostMatrix c = random_points(rng, 30);
  int polls = 0;
  const ColonyResult r = solve_colony(c, {}, [&] { return ++polls > 5; });
  EXPECT_EQ(r.status, ColonyStatus::kStopped);
  EXPECT_EQ(r.iterations, 5);
  EXPECT_EQ(polls, 6);
  expect_consistent(c, r);

  const ColonyResult now = solve_colony(c, {}, [] { return true; });
  EXPECT_EQ(now.status, ColonyStatus::kStopped);
  EXPECT_EQ(now.iterations, 0);
  EXPECT_EQ(now.order, plan::nearest_neighbour_order(c));
  expect_consistent(c, now);
}

TEST(Colony, ProgressCurveIsNonIncreasing) {
  util::Rng rng(28);
  const CostMatrix c = random_points(rng, 40);
  for (const char* variant : {"acs", "mmas"}) {
    ColonyOptions opt;
    opt.variant = variant;
    opt.iterations = 100;
    const ColonyResult r = solve_colony(c, opt);
    expect_consistent(c, r);
    EXPECT_GE(r.progress.size(), 2u);
  }
}

TEST(Colony, EdgeCases) {
  for (int n = 0; n <= 2; ++n) {
    util::Rng rng(29 + n);
    const CostMatrix c = random_points(rng, n);
    const ColonyResult r = solve_colony(c);
    expect_consistent(c, r);
    if (n == 2) {
      EXPECT_NEAR(r.cost, brute_force(c), kTol);
    }
  }
  // All points at the start: zero costs must not produce NaN or infinite pheromone.
  const CostMatrix zero(6);
  const ColonyResult r = solve_colony(zero);
  expect_consistent(zero, r);
  EXPECT_EQ(r.cost, 0.0);
}

}  // namespace
}  // namespace tdctm::aco
