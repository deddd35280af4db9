#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "tdctm/plan/tour.hpp"
#include "tdctm/util/rng.hpp"

namespace tdctm::plan {
namespace {

constexpr double kTol = 1e-9;

CostMatrix random_points(util::Rng& rng, int n) {
  auto draw = [&] {
    return Point3{rng.uniform(0, 1000), rng.uniform(0, 1000), rng.uniform(75, 125)};
  };
  const Point3 start = draw();
  std::vector<Point3> pts;
  for (int i = 0; i < n; ++i) pts.push_back(draw());
  return CostMatrix::from_points(start, pts);
}

// Symmetric but not metric: the algorithms must not rely on the triangle inequality.
CostMatrix random_dense(util::Rng& rng, int n) {
  CostMatrix c(n);
  for (int i = 0; i <= n; ++i) {
    for (int j = i + 1; j <= n; ++j) c.set(i, j, rng.uniform(1, 100));
  }
  return c;
}

double brute_force(const CostMatrix& c) {
  std::vector<int> p(c.num_points());
  std::iota(p.begin(), p.end(), 0);
  double best = std::numeric_limits<double>::infinity();
  do {
    best = std::min(best, open_path_cost(c, p));
  } while (std::next_permutation(p.begin(), p.end()));
  return best;
}

std::vector<int> random_permutation(util::Rng& rng, int n) {
  std::vector<int> p(n);
  std::iota(p.begin(), p.end(), 0);
  for (int k = n - 1; k > 0; --k) std::swap(p[k], p[rng.below(k + 1)]);
  return p;
}

TEST(CostMatrix, FromPointsIsEuclideanAndSymmetric) {
  const CostMatrix c = CostMatrix::from_points({0, 0, 0}, {{3, 4, 0}, {3, 4, 12}});
  ASSERT_EQ(c.num_points(), 2);
  ASSERT_EQ(c.size(), 3);
  EXPECT_DOUBLE_EQ(c(0, 1), 5.0);
  EXPECT_DOUBLE_EQ(c(1, 0), 5.0);
  EXPECT_DOUBLE_EQ(c(0, 2), 13.0);
  EXPECT_DOUBLE_EQ(c(1, 2), 12.0);
  EXPECT_DOUBLE_EQ(c(2, 1), 12.0);
  EXPECT_EQ(CostMatrix::from_points({1, 2, 3}, {}).num_points(), 0);
}

TEST(CostMatrix, FromDenseChecksItsInput) {
  const CostMatrix c = CostMatrix::from_dense({0, 1, 2, 1, 0, 3, 2, 3, 0});
  EXPECT_EQ(c.num_points(), 2);
  EXPECT_DOUBLE_EQ(c(1, 2), 3.0);
  EXPECT_DOUBLE_EQ(c(2, 0), 2.0);
  EXPECT_EQ(CostMatrix::from_dense({0}).num_points(), 0);
  EXPECT_THROW(CostMatrix::from_dense({}), std::invalid_argument);
  EXPECT_THROW(CostMatrix::from_dense({0, 1, 1}), std::invalid_argument);
  EXPECT_THROW(CostMatrix::from_dense({0, 1, 2, 0}), std::invalid_argument);    // asymmetric
  EXPECT_THROW(CostMatrix::from_dense({0, -1, -1, 0}), std::invalid_argument);  // negative
  EXPECT_THROW(CostMatrix::from_dense({0, NAN, NAN, 0}), std::invalid_argument);
  CostMatrix m(2);
  EXPECT_THROW(m.set(0, 3, 1.0), std::invalid_argument);
  EXPECT_THROW(m.set(0, 1, -1.0), std::invalid_argument);
  EXPECT_THROW(CostMatrix(-1), std::invalid_argument);
}

TEST(OpenPathCost, ByHand) {
  // start (0,0,0); points 0 = (3,4,0), 1 = (3,0,0), 2 = (0,0,0).
  const CostMatrix c = CostMatrix::from_points({0, 0, 0}, {{3, 4, 0}, {3, 0, 0}, {0, 0, 0}});
  EXPECT_DOUBLE_EQ(open_path_cost(c, {1, 0, 2}), 3.0 + 4.0 + 5.0);
  EXPECT_DOUBLE_EQ(open_path_cost(c, {2, 1, 0}), 0.0 + 3.0 + 4.0);
  EXPECT_DOUBLE_EQ(open_path_cost(c, {0}), 5.0);  // partial routes are allowed
  EXPECT_DOUBLE_EQ(open_path_cost(c, {}), 0.0);
  EXPECT_THROW(open_path_cost(c, {3}), std::invalid_argument);
  EXPECT_THROW(open_path_cost(c, {-1}), std::invalid_argument);

  // No return edge: a huge cost back to the start from the last point is never paid.
  CostMatrix d(2);
  d.set(0, 1, 1.0);
  d.set(1, 2, 2.0);
  d.set(0, 2, 1000.0);
  EXPECT_DOUBLE_EQ(open_path_cost(d, {0, 1}), 3.0);
  EXPECT_DOUBLE_EQ(open_path_cost(d, {1, 0}), 1002.0);
}

TEST(IsPermutationOf, Basics) {
  EXPECT_TRUE(is_permutation_of({}, 0));
  EXPECT_TRUE(is_permutation_of({2, 0, 1}, 3));
  EXPECT_FALSE(is_permutation_of({0, 0, 1}, 3));
  EXPECT_FALSE(is_permutation_of({0, 1}, 3));
  EXPECT_FALSE(is_permutation_of({0, 1, 3}, 3));
}

TEST(NearestNeighbour, GreedyOnALineWithTiesToLowestIndex) {
  // Start at x = 0; points at x = 1 (two of them: indices 1 and 3), 5, -2.
  const CostMatrix c =
      CostMatrix::from_points({0, 0, 0}, {{5, 0, 0}, {1, 0, 0}, {-2, 0, 0}, {1, 0, 0}});
  EXPECT_EQ(nearest_neighbour_order(c), (std::vector<int>{1, 3, 2, 0}));
  EXPECT_TRUE(nearest_neighbour_order(CostMatrix(0)).empty());
}

TEST(Exact, EqualsBruteForceOnManyRandomInstances) {
  util::Rng rng(42);
  for (int trial = 0; trial < 90; ++trial) {
    const int n = trial % 9;  // 0..8
    const CostMatrix c = trial % 2 == 0 ? random_points(rng, n) : random_dense(rng, n);
    const std::vector<int> order = exact_order(c);
    ASSERT_TRUE(is_permutation_of(order, n)) << "trial " << trial;
    EXPECT_NEAR(open_path_cost(c, order), brute_force(c), kTol) << "trial " << trial << " n " << n;
  }
}

// One table answers every start and every subset of its points: each answer equals the
// exact order of that subset's own matrix, from that start.
TEST(SubsetPaths, EverySubsetFromAnyStartEqualsItsOwnExactOrder) {
  util::Rng rng(7);
  const int n = 7;
  const CostMatrix c = random_points(rng, n);
  SubsetPaths t;
  t.build(c);
  ASSERT_EQ(t.num_points(), n);
  std::vector<int> order;
  for (std::uint64_t S = 1; S < (std::uint64_t{1} << n); S += 5) {
    std::vector<int> members;
    for (int k = 0; k < n; ++k)
      if (S >> k & 1) members.push_back(k);
    const int m = static_cast<int>(members.size());
    std::vector<double> from(n, 0.0);
    for (int k : members) from[k] = rng.uniform(1, 500);  // a start of its own
    CostMatrix sub(m);
    for (int i = 0; i < m; ++i) {
      sub.set(0, i + 1, from[members[i]]);
      for (int j = i + 1; j < m; ++j) sub.set(i + 1, j + 1, c(members[i] + 1, members[j] + 1));
    }
    t.path(S, from.data(), order);
    ASSERT_EQ(static_cast<int>(order.size()), m);
    std::vector<int> as_sub;
    for (int k : order) as_sub.push_back(static_cast<int>(std::find(members.begin(), members.end(), k) - members.begin()));
    ASSERT_TRUE(is_permutation_of(as_sub, m));
    EXPECT_NEAR(open_path_cost(sub, as_sub), brute_force(sub), kTol) << "subset " << S;
  }
  EXPECT_THROW(t.build(random_points(rng, kMaxExactPoints + 1)), std::invalid_argument);
}

TEST(Exact, RejectsTooManyPoints) {
  util::Rng rng(1);
  EXPECT_THROW(exact_order(random_points(rng, kMaxExactPoints + 1)), std::invalid_argument);
}

// Full-cost enumeration of every 2-opt and Or-opt move: checks the O(1) deltas independently.
double best_neighbour_gain(const CostMatrix& c, const std::vector<int>& order) {
  const int n = static_cast<int>(order.size());
  const double base = open_path_cost(c, order);
  double best = 0.0;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      std::vector<int> t = order;
      std::reverse(t.begin() + i, t.begin() + j + 1);
      best = std::max(best, base - open_path_cost(c, t));
    }
  }
  for (int len = 1; len <= 3; ++len) {
    for (int i = 0; i + len <= n; ++i) {
      std::vector<int> seg(order.begin() + i, order.begin() + i + len);
      std::vector<int> rest(order.begin(), order.begin() + i);
      rest.insert(rest.end(), order.begin() + i + len, order.end());
      for (int rev = 0; rev < 2; ++rev) {
        for (int p = 0; p <= static_cast<int>(rest.size()); ++p) {
          std::vector<int> t = rest;
          t.insert(t.begin() + p, seg.begin(), seg.end());
          best = std::max(best, base - open_path_cost(c, t));
        }
        std::reverse(seg.begin(), seg.end());
      }
    }
  }
  return best;
}

TEST(LocalSearch, NeverWorseAndAtALocalOptimum) {
  util::Rng rng(7);
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 2 + trial % 19;
    const CostMatrix c = trial % 3 == 0 ? random_dense(rng, n) : random_points(rng, n);
    LocalSearchOptions opt;
    opt.improvement = trial % 2 == 0 ? Improvement::kFirst : Improvement::kBest;
    std::vector<int> order = random_permutation(rng, n);
    const double start = open_path_cost(c, order);
    const LocalSearchResult r = local_search(c, order, opt);
    ASSERT_TRUE(is_permutation_of(order, n));
    EXPECT_LE(r.cost, start + kTol);
    EXPECT_NEAR(r.cost, open_path_cost(c, order), kTol);
    EXPECT_TRUE(r.converged);
    EXPECT_LT(best_neighbour_gain(c, order), 1e-6) << "trial " << trial;
  }
}

TEST(LocalSearch, EachNeighbourhoodAloneNeverWorse) {
  util::Rng rng(8);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 1 + trial % 25;
    const CostMatrix c = random_points(rng, n);
    for (int mode = 0; mode < 3; ++mode) {
      LocalSearchOptions opt;
      opt.two_opt = mode != 1;
      opt.or_opt = mode != 0;
      opt.or_opt_max_segment = 1 + trial % 3;
      std::vector<int> order = random_permutation(rng, n);
      const double start = open_path_cost(c, order);
      const LocalSearchResult r = local_search(c, order, opt);
      ASSERT_TRUE(is_permutation_of(order, n));
      EXPECT_LE(r.cost, start + kTol);
    }
  }
}

TEST(LocalSearch, MatchesBruteForceOnMostSmallInstances) {
  util::Rng rng(9);
  int matches = 0;
  const int trials = 100;
  for (int trial = 0; trial < trials; ++trial) {
    const int n = 6 + trial % 3;  // 6..8
    const CostMatrix c = random_points(rng, n);
    std::vector<int> order = nearest_neighbour_order(c);
    const LocalSearchResult r = local_search(c, order);
    if (r.cost <= brute_force(c) + kTol) ++matches;
  }
  EXPECT_GE(matches, 85) << matches << " of " << trials;
}

TEST(LocalSearch, MoveCapAndBadInput) {
  util::Rng rng(10);
  const CostMatrix c = random_points(rng, 30);
  std::vector<int> order = random_permutation(rng, 30);
  const std::vector<int> start = order;
  LocalSearchOptions opt;
  opt.max_moves = 0;
  LocalSearchResult r = local_search(c, order, opt);
  EXPECT_EQ(order, start);
  EXPECT_EQ(r.moves, 0);
  EXPECT_FALSE(r.converged);
  opt.max_moves = 3;
  r = local_search(c, order, opt);
  EXPECT_EQ(r.moves, 3);
  EXPECT_FALSE(r.converged);
  EXPECT_LT(r.cost, open_path_cost(c, start));

  // A sweep cap and an absolute least gain: one first-improvement sweep of 2-opt applies every
  // move it meets and stops; with no gain large enough, nothing moves.
  LocalSearchOptions one;
  one.or_opt = false;
  one.max_sweeps = 1;
  std::vector<int> swept = start;
  const auto r1 = local_search(c, swept, one);
  EXPECT_GT(r1.moves, 0);
  EXPECT_FALSE(r1.converged);
  one.max_sweeps = 0;
  one.min_gain = 1e9;
  swept = start;
  EXPECT_EQ(local_search(c, swept, one).moves, 0);
  EXPECT_EQ(swept, start);
  one.min_gain = -1;
  EXPECT_NE(one.validate().find("min_gain = -1"), std::string::npos);
  one.min_gain = 0;
  one.max_sweeps = -2;
  EXPECT_NE(one.validate().find("max_sweeps = -2"), std::string::npos);

  std::vector<int> bad = {0, 1};
  EXPECT_THROW(local_search(c, bad), std::invalid_argument);
  opt.or_opt_max_segment = 0;
  EXPECT_NE(opt.validate().find("or_opt_max_segment = 0"), std::string::npos);
  EXPECT_THROW(local_search(c, order, opt), std::invalid_argument);
}

TEST(BuildTour, CutoffChoosesTheMethod) {
  util::Rng rng(11);
  const CostMatrix c8 = random_points(rng, 8);
  TourOptions opt;
  opt.exact_max_points = 8;
  TourResult r = solve_tour(c8, opt);
  EXPECT_EQ(r.method, TourMethod::kExact);
  EXPECT_NEAR(r.cost, brute_force(c8), kTol);
  opt.exact_max_points = 7;
  r = solve_tour(c8, opt);
  EXPECT_EQ(r.method, TourMethod::kHeuristic);
  EXPECT_GE(r.cost, brute_force(c8) - kTol);
  EXPECT_TRUE(is_permutation_of(r.order, 8));

  const CostMatrix c12 = random_points(rng, 12);
  const CostMatrix c13 = random_points(rng, 13);
  EXPECT_EQ(solve_tour(c12).method, TourMethod::kExact);  // default cutoff 12
  EXPECT_EQ(solve_tour(c13).method, TourMethod::kHeuristic);
  EXPECT_NEAR(solve_tour(c12).cost, open_path_cost(c12, exact_order(c12)), kTol);

  opt.exact_max_points = kMaxExactPoints + 1;
  EXPECT_THROW(solve_tour(c8, opt), std::invalid_argument);
  opt.exact_max_points = -1;
  EXPECT_NE(opt.validate().find("exact_max_points = -1"), std::string::npos);
}

TEST(BuildTour, EdgeCasesZeroOneTwoPoints) {
  for (const int cutoff : {0, 1, 12}) {
    TourOptions opt;
    opt.exact_max_points = cutoff;
    EXPECT_TRUE(build_tour(CostMatrix(0), opt).empty());
    EXPECT_EQ(solve_tour(CostMatrix(0), opt).cost, 0.0);

    const CostMatrix one = CostMatrix::from_points({0, 0, 0}, {{1, 0, 0}});
    EXPECT_EQ(build_tour(one, opt), (std::vector<int>{0}));
    EXPECT_DOUBLE_EQ(solve_tour(one, opt).cost, 1.0);

    // With two points the nearer one goes first: 1 + 3 < 2 + 3.
    const CostMatrix two = CostMatrix::from_points({0, 0, 0}, {{2, 0, 0}, {-1, 0, 0}});
    EXPECT_EQ(build_tour(two, opt), (std::vector<int>{1, 0}));
    EXPECT_DOUBLE_EQ(solve_tour(two, opt).cost, 4.0);
  }
}

TEST(BuildTour, NeverWorseThanTheInitialOrder) {
  util::Rng rng(12);
  for (int trial = 0; trial < 10; ++trial) {
    const int n = 20 + 10 * trial;
    const CostMatrix c = random_points(rng, n);
    TourOptions strong;
    strong.perturbations = 100;
    strong.seed = trial;
    const std::vector<int> good = build_tour(c, strong);

    TourOptions weak;
    weak.local_search.two_opt = false;
    weak.local_search.or_opt = false;  // nearest neighbour only, unless the initial order wins
    weak.initial_order = good;
    const TourResult r = solve_tour(c, weak);
    EXPECT_LE(r.cost, open_path_cost(c, good) + kTol);

    weak = TourOptions{};
    weak.initial_order = good;
    EXPECT_LE(solve_tour(c, weak).cost, open_path_cost(c, good) + kTol);
  }
  TourOptions bad;
  bad.initial_order = {0, 0};
  EXPECT_THROW(build_tour(random_points(rng, 2), bad), std::invalid_argument);
  EXPECT_THROW(build_tour(random_points(rng, 3), bad), std::invalid_argument);
}

TEST(BuildTour, PerturbationsAreDeterministicAndNeverHurt) {
  util::Rng rng(13);
  int improved = 0;
  for (int trial = 0; trial < 6; ++trial) {
    const CostMatrix c = random_points(rng, 60);
    const double plain = solve_tour(c).cost;
    for (const Perturbation kind : {Perturbation::kDoubleBridge, Perturbation::kRandomRestart}) {
      TourOptions opt;
      opt.perturbations = 30;
      opt.perturbation = kind;
      opt.seed = 5;
      const TourResult a = solve_tour(c, opt);
      const TourResult b = solve_tour(c, opt);
      EXPECT_EQ(a.order, b.order);
      EXPECT_LE(a.cost, plain + kTol);
      if (a.cost < plain - kTol) ++improved;
    }
  }
  EXPECT_GT(improved, 0);
}

TEST(BuildTour, HeuristicIsNearOptimalOnSmallInstances) {
  util::Rng rng(14);
  int matches = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const CostMatrix c = random_points(rng, 8);
    TourOptions opt;
    opt.exact_max_points = 0;
    opt.perturbations = 20;
    if (solve_tour(c, opt).cost <= brute_force(c) + kTol) ++matches;
  }
  EXPECT_GE(matches, 38);
}

}  // namespace
}  // namespace tdctm::plan
