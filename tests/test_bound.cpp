// The mission-time lower bound (harness/bound.hpp): each step of its proof, exactness where the
// optimum is known, and that no solver's run ever beats it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/bound.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/scenario/load.hpp"
#include "tdctm/util/rng.hpp"

using namespace tdctm;
using namespace tdctm::harness;

namespace {

scenario::Params params(int K, scenario::Fading f = scenario::Fading::kRician) {
  auto p = scenario::load_scenario("");
  p.gts.count = K;
  p.channel.fading = f;
  return p;
}

std::vector<std::vector<double>> random_gaps(util::Rng& rng, int n) {
  std::vector<std::vector<double>> g(n + 1, std::vector<double>(n + 1, 0.0));
  for (int i = 0; i <= n; ++i)
    for (int j = i + 1; j <= n; ++j)
      g[i][j] = g[j][i] = rng.uniform() < 0.3 ? 0.0 : rng.uniform(0, 100);
  return g;
}

double brute_force(const std::vector<std::vector<double>>& g) {
  std::vector<int> order(g.size() - 1);
  std::iota(order.begin(), order.end(), 1);
  double best = INFINITY;
  do {
    double len = 0;
    int prev = 0;
    for (int j : order) len += g[prev][j], prev = j;
    best = std::min(best, len);
  } while (std::next_permutation(order.begin(), order.end()));
  return best;
}

}  // namespace

TEST(Bound, ExactPathIsTheBruteForceOptimum) {
  util::Rng rng(7);
  for (int t = 0; t < 20; ++t) {
    const auto g = random_gaps(rng, 1 + t % 7);
    EXPECT_NEAR(exact_path(g), brute_force(g), 1e-9) << t;
  }
}

TEST(Bound, OneTreeNeverExceedsTheExactPathAndIsNotTrivial) {
  util::Rng rng(11);
  double sum_lb = 0, sum_exact = 0;
  for (int t = 0; t < 20; ++t) {
    const auto g = random_gaps(rng, 9);
    const double exact = exact_path(g), lb = one_tree_bound(g);
    EXPECT_LE(lb, exact + 1e-9) << t;
    sum_lb += lb, sum_exact += exact;
  }
  ASSERT_GT(sum_exact, 0);
  EXPECT_GT(sum_lb / sum_exact, 0.8) << sum_lb / sum_exact;  // the Lagrangian raises the plain spanning tree close to the optimum
  // Beyond kExactGts the bound is the larger of the 1-tree and a subset's exact path: both below
  // the full path, which is checked against a path every order can only lengthen.
  const auto g = random_gaps(rng, kExactGts + 4);
  double any_order = 0;
  for (int j = 1; j < static_cast<int>(g.size()); ++j) any_order += g[j - 1][j];
  EXPECT_LE(path_lower_bound(g), any_order + 1e-9);
}

TEST(Bound, EveryWokenGtLiesInsideItsDiskAndAnOpenColumn) {
  // Parts 1 and 5 of the proof, against the environment: random flights in the rician mode,
  // every GT woken at a step lies horizontally within r_k of the UAV, and the UAV's column is
  // open in that GT's shadow map.
  const auto p = params(25);
  const env::World w(p);
  const WakeShadows sh(w);
  env::Env e(w.params, w.city, w.model);
  int woken = 0;
  for (int r = 0; r < 6; ++r) {
    const auto real = env::make_realization(p, w.city, r);
    const auto b = mission_lower_bound(w, real, &sh);
    util::Rng rng(100 + r);
    e.reset(real);
    while (!e.done()) {
      const auto& s = e.step({rng.uniform(0, 20), rng.uniform(0, 3.14159), rng.uniform(0, 6.28318)});
      for (int k : s.woken) {
        const Vec3 g = w.city.gt(k);
        EXPECT_LE(std::hypot(s.position.x - g.x, s.position.y - g.y), b.radius_m[k] + 1e-9);
        const auto win = sh.window(k, b.radius_m[k]);
        const int i = static_cast<int>(std::floor(s.position.x / kColumnM)) - win->i0;
        const int j = static_cast<int>(std::floor(s.position.y / kColumnM)) - win->j0;
        ASSERT_TRUE(i >= 0 && j >= 0 && i < win->n && j < win->n) << k;
        EXPECT_TRUE(win->open[static_cast<size_t>(j) * win->n + i]) << "GT " << k;
        ++woken;
      }
    }
  }
  EXPECT_GT(woken, 20);
}

TEST(Bound, AShadowedColumnHasNoLineOfSightAnywhere) {
  // Section 5's convexity argument, against the city's LoS: in every column a shadow map calls
  // closed, random points at random heights of the flight band are NLoS from the GT; and
  // closed columns exist (the paper's city shadows a good part of every disk).
  const auto p = params(6);
  const env::World w(p);
  const WakeShadows sh(w);
  util::Rng rng(5);
  int closed = 0, open = 0;
  for (int k = 0; k < 6; ++k) {
    const auto win = sh.window(k, 250.0);
    const Vec3 g = w.city.gt(k);
    for (int dj = 0; dj < win->n; ++dj)
      for (int di = 0; di < win->n; ++di) {
        const double x0 = (win->i0 + di) * kColumnM, y0 = (win->j0 + dj) * kColumnM;
        const double cx = std::clamp(g.x, x0, x0 + kColumnM), cy = std::clamp(g.y, y0, y0 + kColumnM);
        if (std::hypot(cx - g.x, cy - g.y) > 250.0 || x0 >= p.city.area_m || y0 >= p.city.area_m)
          continue;
        if (win->open[static_cast<size_t>(dj) * win->n + di]) {
          ++open;
          continue;
        }
        ++closed;
        for (int t = 0; t < 4; ++t) {
          const Vec3 q{x0 + rng.uniform(0, kColumnM), y0 + rng.uniform(0, kColumnM),
                       rng.uniform(p.uav.z_min_m, p.uav.z_max_m)};
          ASSERT_FALSE(w.city.los(g, q)) << "GT " << k << " column " << di << "," << dj;
        }
      }
  }
  EXPECT_GT(closed, 1000);
  EXPECT_GT(open, 1000);
}

TEST(Bound, TheRegionPathTightensThePaperCitysBound) {
  // The shadowed regions' path is far longer than the gap graph's in the paper's city, and the
  // bound with a shared shadow map equals the one that builds its own.
  const auto p = params(10);
  const env::World w(p);
  const WakeShadows sh(w);
  double gap = 0, region = 0;
  for (int r = 0; r < 5; ++r) {
    const auto real = env::make_realization(p, w.city, r);
    const auto b = mission_lower_bound(w, real, &sh);
    EXPECT_EQ(b.region_gts, 10);
    EXPECT_EQ(b.path_m, std::max(b.gap_path_m, b.region_path_m));
    EXPECT_EQ(b.time_s, mission_lower_bound(w, real).time_s);
    gap += b.gap_path_m / 5, region += b.region_path_m / 5;
  }
  std::printf("K = 10, 5 realizations: gap path %.0f m, region path %.0f m\n", gap, region);
  EXPECT_GT(region, 1.5 * gap);
}

TEST(Bound, ExactWhenTheStartIsAboveTheOnlyGt) {
  // One GT, the UAV at z_min right above it, los_only: the best policy stays (one step) and
  // serves it by maximum-ratio transmission from d = z_min: exactly the bound.
  auto p = params(1, scenario::Fading::kLosOnly);
  const env::World w(p);
  auto real = env::make_realization(p, w.city, 0);
  const Vec3 g = w.city.gt(0);
  real.start = {g.x, g.y, p.uav.z_min_m};
  const auto b = mission_lower_bound(w, real);
  env::Env e(w.params, w.city, w.model);
  const auto res = env::rollout(e, real, [](const env::Env&) { return env::Action{0, 0, 0}; });
  ASSERT_TRUE(res.metrics.success);
  EXPECT_EQ(b.steps, 1);
  EXPECT_NEAR(b.time_s, res.metrics.mission_time_s, 1e-9 * res.metrics.mission_time_s);
}

TEST(Bound, InfiniteWhenAGtCanNeverWake) {
  auto p = params(3);
  p.channel.tx_power_dbm = -60;  // no GT wakes from 75 m, whatever the draw
  const env::World w(p);
  const auto b = mission_lower_bound(w, env::make_realization(p, w.city, 0));
  EXPECT_TRUE(std::isinf(b.time_s));
}

TEST(Bound, NoSolverBeatsItAndTheTablesCarryIt) {
  // Every solver's successful runs, both fading modes, two K: mission time >= the bound; the
  // bound is the same for every solver of a realization; ratios >= 1.
  for (auto f : {scenario::Fading::kRician, scenario::Fading::kLosOnly}) {
    CompareConfig cfg;
    for (int K : {5, 12}) {
      cfg.scenarios.push_back(params(K, f));
      cfg.scenario_labels.push_back("K=" + std::to_string(K));
    }
    cfg.solvers = parse_solver_list("ompl,aco:iterations=40,greedy,scan,random");
    cfg.realizations = 6;
    cfg.jobs = 2;
    cfg.progress = false;
    const auto r = run_compare(cfg);
    int checked = 0;
    for (const auto& x : r.runs) {
      ASSERT_TRUE(std::isfinite(x.lower_bound_s));
      EXPECT_GT(x.lower_bound_s, 0);
      if (!x.success()) continue;
      EXPECT_GE(x.metrics.mission_time_s, x.lower_bound_s)
          << cfg.solvers[x.solver].label() << " realization " << x.realization;
      EXPECT_GE(x.ratio_to_bound(), 1.0);
      ++checked;
      for (const auto& y : r.runs)
        if (y.scenario == x.scenario && y.realization == x.realization)
          EXPECT_EQ(y.lower_bound_s, x.lower_bound_s);
    }
    EXPECT_GT(checked, 30);
    for (const auto& s : r.summary) {
      EXPECT_GT(s.bound_mean, 0);
      if (s.successes > 0) EXPECT_GE(s.ratio_mean, 1.0);
    }
  }
}
