#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "refine/problem.hpp"
#include "refine/refine.hpp"
#include "refine_instances.hpp"
#include "tdctm/env/env.hpp"
#include "tdctm/plan/follower.hpp"
#include "tdctm/util/rng.hpp"

using namespace tdctm;
using tdctm::refine::evaluate;
using tdctm::refine::RefineInput;
using tdctm::refine::RefineOptions;
using tdctm::refine::RefineResult;
namespace detail = tdctm::refine::detail;

namespace {

const std::vector<std::string> kBackends = {"ipopt", "nlopt", "nlopt_cobyla", "ceres"};

double range_m(const env::World& w, double margin_db) {
  return w.los_model.los_range_m() * std::pow(10.0, -margin_db / 20.0);
}

// A world without buildings and with the given GTs (los_only).
std::unique_ptr<env::World> empty_world(std::vector<Vec2> gts) {
  auto p = test::los_scenario(static_cast<int>(gts.size()));
  return std::make_unique<env::World>(p, city::City(1000.0, {}, std::move(gts)));
}

// Every GT has LoS and rho1 >= rho_th * margin (to the range slack) from its point, and every
// point is in the flight box and outside the buildings.
void expect_constraints_hold(const env::World& w, const RefineInput& in, const RefineResult& r,
                             double margin_db) {
  const auto& m = w.los_model;
  const double need = m.threshold() * std::pow(10.0, margin_db / 10.0) * (1 - 1e-5);
  ASSERT_EQ(r.points.size(), in.points.size());
  for (size_t k = 0; k < r.points.size(); ++k) {
    const Vec3 q = r.points[k];
    EXPECT_GE(q.x, -1e-6);
    EXPECT_LE(q.x, 1000 + 1e-6);
    EXPECT_GE(q.z, w.params.uav.z_min_m - 1e-6);
    EXPECT_LE(q.z, w.params.uav.z_max_m + 1e-6);
    EXPECT_FALSE(w.city.inside_building(q));
    for (int j : in.gts[k]) {
      EXPECT_TRUE(w.city.los(w.city.gt(j), q)) << "GT " << j << " from point " << k;
      EXPECT_GE(m.rho1_los_only(q, j, true), need) << "GT " << j << " from point " << k;
    }
  }
}

}  // namespace

// The analytic gradient of the zero-forcing hover agrees with central differences, and its
// value with channel::zf_group_snr.
TEST(RefineProblem, HoverValueAndGradientAreExact) {
  util::Rng rng(11);
  std::vector<Vec2> gts;
  for (int k = 0; k < 8; ++k) gts.push_back({rng.uniform(300, 700), rng.uniform(300, 700)});
  const auto w = empty_world(gts);
  const int nt = w->los_model.antennas();
  for (int size : {1, 2, 3, 5, 8}) {
    std::vector<int> members;
    for (int k = 0; k < size; ++k) members.push_back(k);
    RefineInput in{{0, 0, 100}, {{500, 500, 100}}, {members}};
    const detail::Problem p(*w, in, RefineOptions{}, {{0, members}});
    for (int trial = 0; trial < 5; ++trial) {
      const Vec3 q{rng.uniform(350, 650), rng.uniform(350, 650), rng.uniform(75, 125)};
      double g[3];
      const double h = p.group_hover(0, q, g);
      // The same value through zf_group_snr.
      std::vector<channel::cd> rows(size * nt), gram(nt * nt), linv(nt * nt);
      for (int i = 0; i < size; ++i) {
        const Vec3 gt = w->city.gt(members[i]);
        const double d = dist(q, gt), theta = (gt.x - q.x) / d;
        const double amp = std::sqrt(w->los_model.rho1_los_only(q, members[i], true));
        for (int a = 0; a < nt; ++a)
          rows[i * nt + a] = amp * w->los_model.fading_element(0, 0, members[i], a, theta);
      }
      const double rho2 = channel::zf_group_snr(rows.data(), size, nt, gram.data(), linv.data());
      ASSERT_GT(rho2, 0);
      const double h_ref =
          w->params.gts.file_size_bits / (w->params.channel.bandwidth_hz * std::log2(1 + rho2));
      EXPECT_NEAR(h, h_ref, 1e-12 * h_ref);
      const double step = 1e-4;
      for (int c = 0; c < 3; ++c) {
        Vec3 a = q, b = q;
        (c == 0 ? a.x : c == 1 ? a.y : a.z) += step;
        (c == 0 ? b.x : c == 1 ? b.y : b.z) -= step;
        const double fd =
            (p.group_hover(0, a, nullptr) - p.group_hover(0, b, nullptr)) / (2 * step);
        EXPECT_NEAR(g[c], fd, 1e-6 * std::abs(fd) + 1e-9) << "size " << size << " coord " << c;
      }
    }
  }
}

TEST(RefineProblem, ObjectiveGradientMatchesFiniteDifferences) {
  util::Rng rng(5);
  std::vector<Vec2> gts;
  for (int k = 0; k < 6; ++k) gts.push_back({rng.uniform(0, 1000), rng.uniform(0, 1000)});
  const auto w = empty_world(gts);
  RefineInput in{{10, 20, 80}, {}, {{0, 1}, {2}, {}, {3, 4, 5}}};
  for (int k = 0; k < 4; ++k)
    in.points.push_back({rng.uniform(0, 1000), rng.uniform(0, 1000), 100});
  in.points[2] = in.points[1];  // a zero-length leg: smoothed, still differentiable
  const detail::Problem p(*w, in, RefineOptions{}, {{0, {0, 1}}, {1, {2}}, {3, {3, 4}}, {3, {5}}});
  std::vector<double> x;
  for (auto q : in.points) x.insert(x.end(), {q.x, q.y, q.z});
  std::vector<double> g(x.size());
  p.objective(x.data(), g.data());
  for (size_t i = 0; i < x.size(); ++i) {
    auto xa = x, xb = x;
    xa[i] += 1e-5;
    xb[i] -= 1e-5;
    const double fd = (p.objective(xa.data(), nullptr) - p.objective(xb.data(), nullptr)) / 2e-5;
    EXPECT_NEAR(g[i], fd, 1e-6) << "variable " << i;
  }
}

// The Hessian given to Ipopt agrees with central differences of the Lagrangian's gradient.
TEST(RefineProblem, HessianMatchesFiniteDifferencesOfTheGradient) {
  util::Rng rng(9);
  std::vector<Vec2> gts;
  for (int k = 0; k < 5; ++k) gts.push_back({rng.uniform(300, 700), rng.uniform(300, 700)});
  const auto w = empty_world(gts);
  RefineInput in{{100, 200, 90}, {}, {{0, 1}, {2}, {3, 4}}};
  for (int k = 0; k < 3; ++k)
    in.points.push_back({rng.uniform(300, 700), rng.uniform(300, 700), 100});
  const detail::Problem p(*w, in, RefineOptions{}, {{0, {0, 1}}, {1, {2}}, {2, {3}}, {2, {4}}});
  const int n = p.num_vars(), m = p.num_constraints(), nnz = p.hessian_nnz();
  std::vector<double> x;
  for (auto q : in.points) x.insert(x.end(), {q.x, q.y, q.z});
  std::vector<double> lambda(m);
  for (auto& l : lambda) l = rng.uniform(0, 3);
  const double sigma = 0.7;
  // Gradient of sigma f + sum lambda_j c_j.
  auto lag_grad = [&](const std::vector<double>& xv) {
    std::vector<double> g(n), c(m), jac(3 * m);
    p.objective(xv.data(), g.data());
    for (auto& v : g) v *= sigma;
    p.constraint_values(xv.data(), c.data(), jac.data());
    for (int j = 0; j < m; ++j)
      for (int a = 0; a < 3; ++a) g[3 * p.constraints()[j].point + a] += lambda[j] * jac[3 * j + a];
    return g;
  };
  std::vector<int> row(nnz), col(nnz);
  std::vector<double> val(nnz);
  p.hessian_structure(row.data(), col.data());
  ASSERT_TRUE(p.hessian_values(x.data(), sigma, lambda.data(), val.data()));
  std::vector<double> dense(n * n, 0.0);
  for (int e = 0; e < nnz; ++e) {
    ASSERT_GE(row[e], col[e]);  // lower triangle
    dense[row[e] * n + col[e]] += val[e];
  }
  for (int i = 0; i < n; ++i) {
    auto xa = x, xb = x;
    xa[i] += 1e-4;
    xb[i] -= 1e-4;
    const auto ga = lag_grad(xa), gb = lag_grad(xb);
    for (int r = i; r < n; ++r) {
      const double fd = (ga[r] - gb[r]) / 2e-4;
      EXPECT_NEAR(dense[r * n + i], fd, 1e-7 + 1e-4 * std::abs(fd)) << r << "," << i;
    }
  }
}

// One GT: on the boundary of its disc the hover is the same everywhere, and the hover's slope
// (about 0.004 s/m) is far below the flight's (1 / v_max = 0.05 s/m), so the optimum is the
// point of the disc nearest to the start: at the start's altitude z_min, toward the start.
TEST(Refine, EveryBackendFindsTheNearestPointOfOneDisc) {
  const auto w = empty_world({{700, 500}});
  const double r = range_m(*w, 1.0), z = w->params.uav.z_min_m;
  const Vec3 best{700 - std::sqrt(r * r - z * z), 500, z};
  for (const auto& hover : {"zf", "none"})
    for (const auto& b : kBackends) {
      RefineOptions o;
      o.backend = b;
      o.hover = hover;
      const RefineInput in{{100, 500, z}, {{700, 520, 125}}, {{0}}};
      const auto res = refine::refine(*w, in, o);
      EXPECT_EQ(res.status, "converged") << b << " " << res.message;
      EXPECT_NEAR(dist(res.points[0], best), 0.0, b == "nlopt_cobyla" ? 1e-2 : 1e-3)
          << b << " hover=" << hover << ": " << res.points[0].x << " " << res.points[0].y << " "
          << res.points[0].z << " (" << res.message << ")";
      EXPECT_LT(res.cost_after_s, res.cost_before_s);
      EXPECT_GT(res.iterations, 0);
      EXPECT_GT(res.solve_s, 0);
      EXPECT_GE(res.wall_s, res.solve_s);
      EXPECT_EQ(res.kept_fraction, 1.0);
      EXPECT_EQ(res.repaired, 0);
    }
}

// Two GTs at x = 700 -/+ 60 and a start on the symmetry plane x = 700: the feasible set is the
// lens of the two discs above z_min, and the optimum is its tip toward the start on z = z_min:
// x = 700, z = z_min, y = 500 - sqrt(R^2 - 60^2 - z_min^2). Three constraints are active there
// (both discs and the floor), and the small hover slopes stay inside their normal cone.
TEST(Refine, EveryBackendFindsTheTipOfTwoDiscs) {
  const auto w = empty_world({{640, 500}, {760, 500}});
  const double r = range_m(*w, 1.0), z = w->params.uav.z_min_m;
  const Vec3 best{700, 500 - std::sqrt(r * r - 60 * 60 - z * z), z};
  for (const auto& hover : {"zf", "none"})
    for (const auto& b : kBackends) {
      RefineOptions o;
      o.backend = b;
      o.hover = hover;
      const RefineInput in{{700, 0, z}, {{690, 520, 110}}, {{0, 1}}};
      const auto res = refine::refine(*w, in, o);
      EXPECT_EQ(res.status, "converged") << b << " " << res.message;
      EXPECT_NEAR(dist(res.points[0], best), 0.0, b == "nlopt_cobyla" ? 1e-2 : 1e-3)
          << b << " hover=" << hover << ": " << res.points[0].x << " " << res.points[0].y << " "
          << res.points[0].z << " (" << res.message << ")";
      EXPECT_LT(res.cost_after_s, res.cost_before_s);
    }
}

// Random instances of the default scenario (buildings, los_only): one point above each GT, or
// greedy clusters (zero-forcing groups). Refinement never lengthens the mission on either
// exact cost, and every constraint still holds.
TEST(Refine, NeverLengthensTheMissionAndKeepsEveryGtServed) {
  for (std::uint64_t seed : {1, 2}) {
    const auto p = test::los_scenario(25, seed);
    const env::World w(p);
    const Vec3 start = env::make_realization(p, w.city, 0).start;
    for (int kind = 0; kind < 2; ++kind) {
      const RefineInput in = kind == 0 ? test::above_each_gt(w, start, 125)
                                       : test::clusters(w, start, 110, 150, 4, 1.0);
      for (const auto& b : kBackends) {
        RefineOptions o;
        o.backend = b;
        if (b == "nlopt_cobyla") {
          // About 1 ms per evaluation at 75 variables (its models cost O(n^2 m) per step):
          // only the clustered routes (about 15 points), on a smaller budget.
          if (kind == 0) continue;
          o.max_evaluations = 1500;
          o.rounds = 2;
        }
        const auto res = refine::refine(w, in, o);
        SCOPED_TRACE(b + " seed " + std::to_string(seed) + " kind " + std::to_string(kind));
        EXPECT_EQ(res.violations_before, 0);
        EXPECT_EQ(res.violations_after, 0);
        EXPECT_LE(res.cost_after_s, res.cost_before_s);
        EXPECT_LE(res.stepped_cost_after_s, res.stepped_cost_before_s);
        // A real improvement, not only the guard's fallback to the input.
        EXPECT_LT(res.cost_after_s, 0.95 * res.cost_before_s) << res.message;
        expect_constraints_hold(w, in, res, o.margin_db);
        // The reported cost is the exact evaluation of the returned points.
        const auto c = evaluate(w, in.start, res.points, in.gts, o.margin_db);
        EXPECT_DOUBLE_EQ(c.total_s(), res.cost_after_s);
      }
    }
  }
}

// A building stands between the GT and the point the solvers pick (the nearest point of the
// disc, which they reach without knowing about LoS): the repair moves the point back toward
// its input position until the GT is visible again.
TEST(Refine, RepairRestoresLineOfSightBehindABuilding) {
  auto p = test::los_scenario(1);
  const env::World w(p, city::City(1000.0, {{380, 470, 420, 530, 100}}, {{500, 500}}));
  const double z = p.uav.z_min_m;
  const RefineInput in{{100, 500, z}, {{500, 500, 125}}, {{0}}};
  for (const auto& b : kBackends) {
    RefineOptions o;
    o.backend = b;
    const auto res = refine::refine(w, in, o);
    SCOPED_TRACE(b);
    EXPECT_GE(res.repaired, 1);
    EXPECT_EQ(res.violations_after, 0);
    expect_constraints_hold(w, in, res, o.margin_db);
    EXPECT_LT(res.cost_after_s, res.cost_before_s);
    // The repaired point still improves on the input, and it lies where the LoS ends: a little
    // farther toward the input loses nothing, a little closer to the start loses the GT.
    const Vec3 q = res.points[0];
    EXPECT_TRUE(w.city.los(w.city.gt(0), q));
    EXPECT_LT(q.x, 500 - 1);
  }
}

// An input point out of range of its GT is reported as a violation, and the solve (which
// enforces the range) brings it back: the guard accepts fewer violations at any cost.
TEST(Refine, BringsAnOutOfRangeInputIntoRange) {
  auto p = test::los_scenario(1);
  const env::World w(p, city::City(1000.0, {}, {{500, 500}}));
  const RefineInput in{{100, 500, 80}, {{900, 900, 100}}, {{0}}};  // GT far out of range
  const auto res = refine::refine(w, in, RefineOptions{});
  EXPECT_EQ(res.violations_before, 1);
  EXPECT_EQ(res.violations_after, 0);  // the solve itself brings it into range
}

TEST(Refine, EmptyRouteAndPointsWithoutGts) {
  const auto w = empty_world({{500, 500}});
  const auto empty = refine::refine(*w, RefineInput{{0, 0, 100}, {}, {}}, RefineOptions{});
  EXPECT_TRUE(empty.points.empty());
  EXPECT_EQ(empty.cost_after_s, 0);
  EXPECT_EQ(empty.kept_fraction, 1);
  EXPECT_EQ(empty.message, "");
  // A waypoint that serves nobody moves onto the straight line between its neighbours.
  for (const auto& b : kBackends) {
    RefineOptions o;
    o.backend = b;
    const RefineInput in{{100, 100, 100}, {{300, 700, 100}, {500, 500, 125}}, {{}, {0}}};
    const auto res = refine::refine(*w, in, o);
    SCOPED_TRACE(b);
    EXPECT_LT(res.cost_after_s, res.cost_before_s);
    const Vec3 a = in.start, c = res.points[1], q = res.points[0];
    // Distance from q to the segment a-c.
    const Vec3 ac = c - a;
    const double t = std::clamp(dot(q - a, ac) / dot(ac, ac), 0.0, 1.0);
    EXPECT_LT(dist(q, a + t * ac), 0.5) << res.message;
  }
}

TEST(Refine, RejectsBadOptionsAndInput) {
  EXPECT_EQ(RefineOptions{}.validate(), "");
  auto bad = [](auto mutate) {
    RefineOptions o;
    mutate(o);
    return o.validate();
  };
  EXPECT_NE(bad([](auto& o) { o.backend = "snopt"; }).find("backend"), std::string::npos);
  EXPECT_NE(bad([](auto& o) { o.margin_db = -1; }).find("margin_db"), std::string::npos);
  EXPECT_NE(bad([](auto& o) { o.margin_db = NAN; }).find("margin_db"), std::string::npos);
  EXPECT_NE(bad([](auto& o) { o.max_iterations = 0; }).find("max_iterations"), std::string::npos);
  EXPECT_NE(bad([](auto& o) { o.max_evaluations = 0; }).find("max_evaluations"), std::string::npos);
  EXPECT_NE(bad([](auto& o) { o.tolerance = 0; }).find("tolerance"), std::string::npos);
  EXPECT_NE(bad([](auto& o) { o.tolerance = 2; }).find("tolerance"), std::string::npos);
  EXPECT_NE(bad([](auto& o) { o.smoothing_m = 0; }).find("smoothing_m"), std::string::npos);
  EXPECT_NE(bad([](auto& o) { o.hover = "mrt"; }).find("hover"), std::string::npos);
  EXPECT_NE(bad([](auto& o) { o.rounds = 0; }).find("rounds"), std::string::npos);
  EXPECT_NE(bad([](auto& o) { o.time_limit_s = -1; }).find("time_limit_s"), std::string::npos);
  // The message names the value and the bound.
  EXPECT_EQ(bad([](auto& o) { o.max_iterations = 0; }),
            "RefineOptions.max_iterations = 0 is out of range: must be >= 1");

  const auto w = empty_world({{500, 500}, {600, 500}});
  RefineOptions o;
  o.tolerance = -1;
  const RefineInput ok{{0, 0, 100}, {{500, 500, 100}}, {{0, 1}}};
  EXPECT_THROW(refine::refine(*w, ok, o), std::invalid_argument);
  auto input_error = [&](RefineInput in) {
    try {
      refine::refine(*w, in, RefineOptions{});
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(input_error({{0, 0, 100}, {{500, 500, 100}}, {}}).find("GT lists"), std::string::npos);
  EXPECT_NE(input_error({{0, 0, 100}, {{500, 500, 100}}, {{2}}}).find("outside"),
            std::string::npos);
  EXPECT_NE(input_error({{0, 0, 100}, {{500, 500, 100}, {600, 500, 100}}, {{0}, {0}}})
                .find("more than one point"),
            std::string::npos);
  EXPECT_NE(input_error({{0, 0, 100}, {{NAN, 500, 100}}, {{0}}}).find("not finite"),
            std::string::npos);
}

// The guard: an input that is already optimal comes back unchanged or no worse, and a limit
// of one iteration still returns a valid, no-worse route.
TEST(Refine, GuardKeepsTheResultNoWorseUnderTinyBudgets) {
  const auto p = test::los_scenario(25, 3);
  const env::World w(p);
  const Vec3 start = env::make_realization(p, w.city, 0).start;
  const RefineInput in = test::clusters(w, start, 110, 150, 4, 1.0);
  for (const auto& b : kBackends) {
    RefineOptions o;
    o.backend = b;
    o.max_iterations = 1;
    o.max_evaluations = 5;
    const auto res = refine::refine(w, in, o);
    SCOPED_TRACE(b);
    EXPECT_EQ(res.violations_after, 0);
    EXPECT_LE(res.cost_after_s, res.cost_before_s);
    EXPECT_LE(res.stepped_cost_after_s, res.stepped_cost_before_s);
    EXPECT_NE(res.status, "converged") << res.message;
  }
}

// Refinements may run in parallel threads (the harness does): Ipopt solves are serialised
// (MUMPS is not thread-safe), the other backends share nothing; results equal serial ones.
TEST(Refine, ParallelCallsGiveTheSerialResults) {
  const auto p = test::los_scenario(25, 2);
  const env::World w(p);
  const Vec3 start = env::make_realization(p, w.city, 0).start;
  const RefineInput in = test::clusters(w, start, 110, 150, 4, 1.0);
  for (const std::string b : {"ipopt", "ceres"}) {
    RefineOptions o;
    o.backend = b;
    const auto serial = refine::refine(w, in, o);
    std::vector<RefineResult> par(4);
    std::vector<std::thread> threads;
    for (auto& r : par) threads.emplace_back([&] { r = refine::refine(w, in, o); });
    for (auto& t : threads) t.join();
    for (const auto& r : par) {
      ASSERT_EQ(r.points.size(), serial.points.size());
      for (size_t k = 0; k < r.points.size(); ++k) EXPECT_EQ(r.points[k], serial.points[k]) << b;
      EXPECT_EQ(r.cost_after_s, serial.cost_after_s) << b;
    }
  }
}

// The refinement's model (waypoints only, los_only) leaves out what the environment does: it
// serves every woken GT at every step, en route too, under Rician fading. Flown by the shared
// follower through the scoring environment, the refined routes are still shorter on average
// (measured: 0.91 of the input's mission time over these 12 routes; one of them is longer).
TEST(Refine, RefinedRoutesFlyShorterMissionsInTheRicianEnvironment) {
  double before = 0, after = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    auto p = test::los_scenario(25, seed);
    p.channel.fading = scenario::Fading::kRician;
    const env::World w(p);
    const auto real = env::make_realization(p, w.city, 0);
    for (int kind = 0; kind < 2; ++kind) {
      const RefineInput in = kind == 0 ? test::above_each_gt(w, real.start, 125)
                                       : test::clusters(w, real.start, 110, 150, 4, 1.0);
      const auto res = refine::refine(w, in, RefineOptions{});
      auto fly = [&](const std::vector<Vec3>& pts) {
        plan::Route route;
        for (size_t k = 0; k < pts.size(); ++k) route.push_back({pts[k], in.gts[k]});
        env::Env e(w.params, w.city, w.model);
        const auto m = env::rollout(e, real, plan::follow_route(route)).metrics;
        EXPECT_TRUE(m.success);
        return m.mission_time_s;
      };
      before += fly(in.points);
      after += fly(res.points);
    }
  }
  EXPECT_LT(after, 0.95 * before);
}
