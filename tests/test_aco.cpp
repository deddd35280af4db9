#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "tdctm/harness/solver.hpp"
#include "tdctm/scenario/load.hpp"

using namespace tdctm;
using namespace tdctm::harness;

namespace {
// The shortest open route from the start over every GT at altitude z, by brute force.
double brute_force(const env::World& w, const Vec3& start, double z) {
  std::vector<int> order(w.city.gt_count());
  std::iota(order.begin(), order.end(), 0);
  double best = 1e300;
  do {
    double len = 0;
    Vec3 prev = start;
    for (int k : order) {
      const Vec3 q{w.city.gts()[k].x, w.city.gts()[k].y, z};
      len += dist(prev, q);
      prev = q;
    }
    best = std::min(best, len);
  } while (std::next_permutation(order.begin(), order.end()));
  return best;
}
}  // namespace

TEST(AcoSolver, FindsTheOptimalOpenRouteOnSmallInstances) {
  int cases = 0;
  for (int k = 3; k <= 8; ++k)
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      auto p = scenario::load_scenario("");
      p.gts.count = k;
      p.gts.seed = seed * 17 + k;
      const env::World w(p);
      auto s = registry().create({"aco", {}});
      s->prepare(w, Budget());
      const auto real = env::make_realization(p, w.city, static_cast<int>(seed));
      const auto ep = s->episode(w, real);
      EXPECT_NEAR(ep.info["route_length_m"].get<double>(), brute_force(w, real.start, real.start.z),
                  1e-6)
          << "K = " << k << ", seed " << seed;
      ++cases;
    }
  EXPECT_EQ(cases, 18);
}

TEST(AcoSolver, DeterministicForASeed) {
  auto p = scenario::load_scenario("");
  p.gts.count = 30;
  const env::World w(p);
  const auto real = env::make_realization(p, w.city, 0);
  auto run = [&](const std::string& seed) {
    auto s = registry().create({"aco", {{"seed", seed}, {"local_search", "false"}}});
    s->prepare(w, Budget());
    env::Env e(w.params, w.city, w.model);
    return env::rollout(e, real, s->episode(w, real).policy).metrics.mission_time_s;
  };
  EXPECT_EQ(run("5"), run("5"));
  // The paper's weak settings still work (and are reachable by name).
  auto weak = registry().create({"aco", {{"ants", "5"}, {"iterations", "50"}, {"beta", "0"},
                                         {"local_search", "false"}}});
  weak->prepare(w, Budget());
  env::Env e(w.params, w.city, w.model);
  EXPECT_TRUE(env::rollout(e, real, weak->episode(w, real).policy).metrics.success);
}
