#include <gtest/gtest.h>

#include <cmath>

#include "tdctm/harness/solver.hpp"
#include "tdctm/scenario/load.hpp"
#include "tdctm/util/rng.hpp"

using namespace tdctm;
using namespace tdctm::harness;

namespace {
// Every GT wakes (los_only: LoS and rho1 >= rho_th) from some point of some lane.
int uncovered(const env::World& w, int lanes, double alt, bool along_x) {
  const double D = w.params.city.area_m, pitch = D / lanes;
  int miss = 0;
  for (int k = 0; k < w.city.gt_count(); ++k) {
    bool ok = false;
    for (int i = 0; i < lanes && !ok; ++i)
      for (double a = 0; a <= D && !ok; a += 2.0) {
        const double b = (i + 0.5) * pitch;
        const Vec3 q = along_x ? Vec3{a, b, alt} : Vec3{b, a, alt};
        ok = w.city.los(w.city.gt(k), q) &&
             w.los_model.rho1_los_only(q, k, true) >= w.los_model.threshold();
      }
    miss += !ok;
  }
  return miss;
}
}  // namespace

TEST(Scan, LanesCoverEveryGtInAnEmptyCity) {
  auto p = scenario::load_scenario("");
  p.gts.count = 60;
  p.channel.fading = scenario::Fading::kLosOnly;
  util::Rng r(3);
  std::vector<Vec2> gts;
  for (int k = 0; k < 60; ++k) gts.push_back({r.uniform(0, 1000), r.uniform(0, 1000)});
  const env::World w(p, city::City(1000.0, {}, gts));
  // Geometric coverage (coverage = 1) suffices without buildings.
  auto s = registry().create({"scan", {{"coverage", "1"}}});
  const auto sum = s->prepare(w, Budget());
  ASSERT_EQ(sum.status, Status::kSolved);
  const int lanes = sum.extra["lanes"];
  EXPECT_EQ(uncovered(w, lanes, 125.0, true), 0);
  // Flown to the end, every GT is served without the follower's fallback.
  env::Env e(w.params, w.city, w.model);
  const auto real = env::make_realization(p, w.city, 0);
  const auto res = env::rollout(e, real, s->episode(w, real).policy);
  EXPECT_TRUE(res.metrics.success);
}

TEST(Scan, CoversEveryGtInTheDefaultCity) {
  // The lanes alone reach almost every GT; the few in street canyons, visible only from a
  // narrow cone, are reached by the shared follower after the sweep. Flown, Scan serves all.
  int miss = 0;
  for (std::uint64_t seed : {1, 2, 3}) {
    auto p = scenario::load_scenario("");
    p.gts.count = 40;
    p.gts.seed = seed;
    p.city.seed = seed;
    p.channel.fading = scenario::Fading::kLosOnly;
    const env::World w(p);
    auto s = registry().create({"scan", {}});
    const auto sum = s->prepare(w, Budget());
    miss += uncovered(w, sum.extra["lanes"], 125.0, true);
    env::Env e(w.params, w.city, w.model);
    for (int i = 0; i < 5; ++i) {
      const auto real = env::make_realization(p, w.city, i);
      const auto res = env::rollout(e, real, s->episode(w, real).policy);
      EXPECT_TRUE(res.metrics.success) << "seed " << seed << " realization " << i;
      EXPECT_EQ(res.metrics.violations, 0);
    }
  }
  EXPECT_LE(miss, 3) << "of 120 GTs not covered by the lanes";
}

TEST(Scan, FlightDistanceMatchesLaneGeometry) {
  auto p = scenario::load_scenario("");
  p.channel.fading = scenario::Fading::kLosOnly;
  p.gts.count = 1;
  // One GT at the far end of the sweep: the whole route is flown before it is served.
  const env::World probe(p);
  const auto real = env::make_realization(p, probe.city, 4);
  // coverage = 1: lanes farther apart than the radius, so only the last lane serves the GT.
  auto s = registry().create({"scan", {{"coverage", "1"}}});
  s->prepare(probe, Budget());
  const auto ep = s->episode(probe, real);
  const double route = ep.info["route_length_m"];
  // The lanes: L lanes of D m joined by L - 1 steps of D / L, plus the way to the first corner.
  const auto sum = s->prepare(probe, Budget());
  const int L = sum.extra["lanes"];
  const double pitch = 1000.0 / L;
  const double first_a = real.start.x <= 500 ? 0.0 : 1000.0;
  const double first_b = real.start.y <= 500 ? 0.5 * pitch : 1000 - 0.5 * pitch;
  const double to_first = dist(real.start, {first_a, first_b, 125.0});
  EXPECT_NEAR(route, to_first + L * 1000.0 + (L - 1) * pitch, 1e-6);
  // Where the sweep ends: lane L-1 (counted from the start side), at the far end if L is odd.
  const double last_b = real.start.y <= 500 ? 1000 - 0.5 * pitch : 0.5 * pitch;
  const double last_a = (L % 2 == 1) ? 1000.0 - first_a : first_a;
  const env::World w(p, city::City(1000.0, {}, {{last_a, last_b}}));
  env::Env e(w.params, w.city, w.model);
  const auto res = env::rollout(e, real, s->episode(w, real).policy);
  ASSERT_TRUE(res.metrics.success);
  // The GT wakes within its coverage radius before the corner: the flight is the route less
  // at most that radius (plus one step), and never more than the route.
  EXPECT_LE(res.metrics.flight_distance_m, route + 1e-6);
  EXPECT_GE(res.metrics.flight_distance_m, route - sum.extra["coverage_radius_m"].get<double>() - 50.0);
}
