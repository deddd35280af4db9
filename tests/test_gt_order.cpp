// plan/gt_order: the orders of the unserved GTs that a path-assisted observation reads. Its
// tables are caches of a workspace: no answer may depend on what was asked before.
#include <gtest/gtest.h>

#include <vector>

#include "tdctm/env/world.hpp"
#include "tdctm/plan/follower.hpp"
#include "tdctm/plan/gt_order.hpp"
#include "tdctm/scenario/load.hpp"

namespace tdctm {
namespace {

scenario::Params world(int k, std::uint64_t seed, const char* preset) {
  return scenario::parse_scenario(std::string("preset = \"") + preset + "\"\n[gts]\ncount = " +
                                      std::to_string(k) + "\nseed = " + std::to_string(seed) +
                                      "\n[city]\nseed = " + std::to_string(seed) +
                                      "\n[channel]\nfading = \"los_only\"\n",
                                  "test");
}

struct Answer {
  std::vector<int> order;
  std::vector<Vec3> spots;
  bool covered = false;
  bool operator==(const Answer& o) const {
    if (order != o.order || covered != o.covered || spots.size() != o.spots.size()) return false;
    for (size_t i = 0; i < spots.size(); ++i)
      if (spots[i].x != o.spots[i].x || spots[i].y != o.spots[i].y || spots[i].z != o.spots[i].z)
        return false;
    return true;
  }
};

Answer ask(plan::GtOrders& ws, const env::Env& e, const plan::GtOrderOptions& o) {
  Answer a;
  a.order.resize(8);
  a.spots.resize(8);
  const int n = ws.order(e, o, a.order.data(), 8, a.spots.data(), &a.covered);
  a.order.resize(n);
  a.spots.resize(a.covered ? n : 0);
  return a;
}

// Two missions in two worlds step in turn through one workspace (as a training's envs do),
// each flying toward its first listed GT: at every step, under each choice of options, the
// answer equals a fresh workspace's, and a copy (which starts empty) answers the same.
TEST(GtOrders, AnswersDoNotDependOnWhatWasAskedBefore) {
  const env::World a(world(16, 11, "paper")), b(world(12, 12, "urban"));
  env::Env ea(a.params, a.city, a.model), eb(b.params, b.city, b.model);
  ea.reset(env::make_realization(a.params, a.city, 0));
  eb.reset(env::make_realization(b.params, b.city, 1));
  const std::vector<plan::GtOrderOptions> choices = {{0, 0}, {14, 0}, {14, 10}, {6, 8}};
  plan::GtOrders shared;
  int steps = 0, covered = 0, exact = 0;
  for (int n = 0; n < 400 && !(ea.done() && eb.done()); ++n) {
    for (env::Env* e : {&ea, &eb}) {
      if (e->done()) continue;
      for (const auto& o : choices) {
        plan::GtOrders fresh;
        const Answer got = ask(shared, *e, o), want = ask(fresh, *e, o);
        ASSERT_TRUE(got == want) << "step " << n;
        plan::GtOrders copy(shared);
        ASSERT_TRUE(ask(copy, *e, o) == want) << "step " << n;
        covered += got.covered;
        exact += !got.covered && o.exact >= e->gt_count() - e->served_count();
      }
      const Answer go = ask(shared, *e, choices[1]);
      ASSERT_FALSE(go.order.empty());
      e->step(plan::step_toward(*e, e->position(), e->city().gt(go.order[0])));
      ++steps;
    }
  }
  EXPECT_TRUE(ea.done() && eb.done());
  EXPECT_GT(steps, 20);
  EXPECT_GT(covered, 0);  // the spot tour answered some steps
  EXPECT_GT(exact, 0);    // and the exact path others
}

// The spots of a GT see it on the city map and lie in its approach range; the approach point
// of a GT from afar sees it too.
TEST(GtOrders, SpotsAndApproachPointsSeeTheirGt) {
  const env::World w(world(10, 21, "paper"));
  env::Env e(w.params, w.city, w.model);
  e.reset(env::make_realization(w.params, w.city, 0));
  plan::GtOrders ws;
  for (int k = 0; k < e.gt_count(); ++k) {
    const Vec3 g = e.city().gt(k);
    const auto& spots = ws.spots(e, k);
    ASSERT_FALSE(spots.empty());
    for (const Vec3& s : spots)
      if (spots.size() > 1 || s.z != w.params.uav.z_max_m) {
        EXPECT_TRUE(e.city().los(s, g));
        EXPECT_TRUE(plan::in_approach_range(e, g, s, 1e-6));
      }
    const Vec3 ap = plan::approach_point(e, k);
    EXPECT_TRUE(e.city().los(ap, g) || (ap.x == g.x && ap.y == g.y));
  }
}

}  // namespace
}  // namespace tdctm
