#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "tdctm/env/env.hpp"
#include "tdctm/plan/coverage.hpp"
#include "tdctm/scenario/load.hpp"
#include "tdctm/util/rng.hpp"
#include "test_util.hpp"

using namespace tdctm;
using namespace tdctm::plan;

namespace {

// What `tdctm inspect` computes for GT k from q: LoS by City::los, rho1 of the los_only mode,
// wakes iff rho1 >= rho_th.
bool inspect_wakes(const env::World& w, int k, const Vec3& q, double* snr_db = nullptr) {
  const bool los = w.city.los(w.city.gt(k), q);
  const double rho1 = w.los_model.rho1_los_only(q, k, los);
  if (snr_db) *snr_db = 10 * std::log10(rho1);
  return rho1 >= w.los_model.threshold();
}

Vec3 random_point(util::Rng& r, const scenario::Params& p) {
  return {r.uniform(0, p.city.area_m), r.uniform(0, p.city.area_m),
          r.uniform(p.uav.z_min_m, p.uav.z_max_m)};
}

CoverageOptions coarse(double margin_db = 0) {
  CoverageOptions o;
  o.margin_db = margin_db;
  o.cell_m = 10;
  return o;
}

}  // namespace

TEST(Coverage, MembershipAgreesWithTheLosOnlyComputation) {
  for (const char* preset : {"paper", "high-rise"}) {
    auto p = scenario::load_scenario("");
    scenario::apply_preset(p, preset);
    const env::World w(p);
    const Coverage cov(w, coarse(0));
    util::Rng r(7);
    int wakes = 0, checked = 0;
    std::vector<int> served;
    for (int t = 0; t < 3000; ++t) {
      const Vec3 q = random_point(r, p);
      cov.served_by(q, served);
      size_t pos = 0;
      for (int k = 0; k < w.city.gt_count(); ++k) {
        const bool want = inspect_wakes(w, k, q);
        ASSERT_EQ(cov.serves(k, q), want)
            << preset << " GT " << k << " at " << q.x << "," << q.y << "," << q.z;
        const bool listed = pos < served.size() && served[pos] == k;
        pos += listed;
        EXPECT_EQ(listed, want);
        wakes += want;
        ++checked;
      }
    }
    EXPECT_GT(wakes, 100) << preset;
    // Every grid node: its membership is the exact one.
    for (int t = 0; t < 20000; ++t) {
      const int i = static_cast<int>(r.below(cov.nx())), j = static_cast<int>(r.below(cov.ny()));
      const int l = static_cast<int>(r.below(cov.layers()));
      const int k = static_cast<int>(r.below(w.city.gt_count()));
      ASSERT_EQ(cov.node_serves(k, i, j, l), inspect_wakes(w, k, cov.node(i, j, l)))
          << preset << " node " << i << "," << j << "," << l << " GT " << k;
    }
  }
}

TEST(Coverage, AgreesWithTdctmInspect) {
  // The CLI itself, at a few UAV positions.
  auto p = scenario::load_scenario("");
  const env::World w(p);
  const Coverage cov(w, coarse(0));
  for (const Vec3 q : {Vec3{500, 500, 100}, Vec3{120, 840, 75}, Vec3{900, 60, 125}}) {
    char arg[128];
    std::snprintf(arg, sizeof arg, "inspect --json --uav %.17g,%.17g,%.17g", q.x, q.y, q.z);
    const auto res = test::run_tdctm(arg);
    ASSERT_EQ(res.code, 0) << res.err;
    const auto j = nlohmann::json::parse(res.out);
    for (const auto& g : j["gts"])
      EXPECT_EQ(cov.serves(g["k"].get<int>(), q), g["wakes"].get<bool>()) << "GT " << g["k"];
  }
}

TEST(Coverage, MarginAndClearanceShrinkTheRegion) {
  auto p = scenario::load_scenario("");
  scenario::apply_preset(p, "high-rise");
  const env::World w(p);
  CoverageOptions o = coarse(1.0);
  o.clearance_m = 3.0;
  const Coverage cov(w, o);
  const Obstacles walls(w.city, 0.0, 3.0);
  EXPECT_NEAR(cov.wake_range_m(), w.los_model.los_range_m() * std::pow(10.0, -1.0 / 20), 1e-9);
  util::Rng r(11);
  int in = 0;
  for (int t = 0; t < 3000; ++t) {
    const Vec3 q = random_point(r, p);
    for (int k = 0; k < w.city.gt_count(); ++k) {
      double snr_db;
      const bool wake = inspect_wakes(w, k, q, &snr_db);
      const bool want = wake && snr_db >= 1.0 - 1e-12 && walls.point_free(q);
      ASSERT_EQ(cov.serves(k, q), want);
      in += want;
    }
  }
  EXPECT_GT(in, 50);
}

TEST(Coverage, EmptyCityRegionIsTheBallCapOfTheWakeRange) {
  auto p = scenario::load_scenario("");
  p.gts.count = 3;
  const env::World w(p, city::City(1000.0, {}, {{500, 500}, {0, 0}, {990, 10}}));
  const Coverage cov(w, coarse(1.0));
  const double R = cov.wake_range_m();
  util::Rng r(3);
  for (int t = 0; t < 5000; ++t) {
    const Vec3 q = random_point(r, p);
    for (int k = 0; k < 3; ++k) ASSERT_EQ(cov.serves(k, q), dist(q, w.city.gt(k)) <= R);
  }
  // The nearest point of GT 0's region to a far point: within the node error of the exact one.
  const Vec3 far{100, 500, 100};
  const auto n = cov.nearest(0, far);
  ASSERT_TRUE(n.found);
  EXPECT_TRUE(cov.serves(0, n.point));
  const Vec3 g = w.city.gt(0);
  // Exact: the closest point of the ball cap {|q - g| <= R, z in [75, 125]} to `far`.
  double exact = std::numeric_limits<double>::infinity();
  for (double z = 75; z <= 125; z += 0.05) {
    const double rr = std::sqrt(std::max(0.0, R * R - z * z));
    const double dxy = std::hypot(far.x - g.x, far.y - g.y);
    exact = std::min(exact, std::hypot(std::max(0.0, dxy - rr), far.z - z));
  }
  EXPECT_GE(n.distance_m, exact - 1e-9);
  EXPECT_LE(n.distance_m, exact + cov.node_error_m());
  EXPECT_LE(cov.distance_lower_bound(0, far), exact + 1e-9);
  EXPECT_EQ(cov.nearest(0, {500, 510, 100}).distance_m, 0.0);
}

TEST(Coverage, NearestIsTheNearestMemberNode) {
  auto p = scenario::load_scenario("");
  scenario::apply_preset(p, "high-rise");
  const env::World w(p);
  const Coverage cov(w, coarse(1.0));
  util::Rng r(5);
  int tested = 0;
  for (int t = 0; t < 300; ++t) {
    const int k = static_cast<int>(r.below(w.city.gt_count()));
    if (!cov.coverable(k)) continue;
    const Vec3 q = random_point(r, p);
    if (cov.serves(k, q)) continue;
    double best = std::numeric_limits<double>::infinity();
    for (int l = 0; l < cov.layers(); ++l)
      for (int j = 0; j < cov.ny(); ++j)
        for (int i = 0; i < cov.nx(); ++i)
          if (cov.node_serves(k, i, j, l)) best = std::min(best, dist(q, cov.node(i, j, l)));
    const auto n = cov.nearest(k, q);
    ASSERT_TRUE(n.found);
    EXPECT_TRUE(cov.serves(k, n.point));
    EXPECT_NEAR(n.distance_m, best, cov.node_error_m());
    EXPECT_GE(n.distance_m, best - 1e-9);
    ++tested;
  }
  EXPECT_GT(tested, 100);
}

// The margin's evidence: the real environment in the rician mode, the UAV parked (v = 0) on the
// edge of the region of a given margin, one broadcast per fading draw.
TEST(Coverage, RicianWakeRateAtTheRegionEdge) {
  auto p = scenario::load_scenario("");
  const env::World w(p);
  env::Env e(w.params, w.city, w.model);
  const int draws = 4000;
  double rates[4];
  for (int mi = 0; mi < 4; ++mi) {
    const double margin = mi;
    const double R = w.los_model.los_range_m() * std::pow(10.0, -margin / 20);
    util::Rng r(100 + mi);
    int woke = 0, n = 0;
    while (n < draws) {
      // A GT and a direction with line of sight at distance R inside the flight band.
      const int k = static_cast<int>(r.below(w.city.gt_count()));
      const Vec3 g = w.city.gt(k);
      const double z = r.uniform(p.uav.z_min_m, p.uav.z_max_m), az = r.uniform(0, 6.283185307);
      const double h = std::sqrt(R * R - z * z);
      const Vec3 q{g.x + h * std::cos(az), g.y + h * std::sin(az), z};
      if (!e.admissible(q) || !w.city.los(g, q)) continue;
      env::Realization real;
      real.start = q;
      real.fading_seed = util::hash_draw(99, n);
      e.reset(real);
      e.step({0, 0, 0});
      woke += e.observation()[k] > 0.5f;
      ++n;
    }
    rates[mi] = static_cast<double>(woke) / draws;
    std::printf("margin %d dB: wake rate at the region edge %.3f (%d draws)\n", mi, rates[mi],
                draws);
  }
  EXPECT_NEAR(rates[0], 0.5, 0.05);  // on the los_only edge, fading wakes about half
  for (int i = 1; i < 4; ++i) EXPECT_GT(rates[i], rates[i - 1]);
  EXPECT_GT(rates[1], 0.7);  // the default margin
}
