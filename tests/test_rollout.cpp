#include <gtest/gtest.h>

#include <string>

#include "tdctm/env/env.hpp"
#include "tdctm/plan/coverage.hpp"
#include "tdctm/plan/hover.hpp"
#include "tdctm/plan/rollout.hpp"
#include "tdctm/scenario/load.hpp"

using namespace tdctm;
using namespace tdctm::plan;

namespace {

scenario::Params params(int K, scenario::Fading fading = scenario::Fading::kLosOnly) {
  auto p = scenario::load_scenario("");
  p.gts.count = K;
  p.channel.fading = fading;
  return p;
}

// The hover plan's route: one waypoint per point, tagged with its GTs.
Route route_of(const HoverPlan& plan) {
  Route r;
  for (const auto& h : plan.points) r.push_back({h.position, h.gts});
  return r;
}

HoverPlanner planner(const env::World& w, const Coverage& cov) {
  HoverOptions o;
  o.ils_iterations = 30;
  return HoverPlanner(w, cov, o);
}

CoverageOptions coverage_options() {
  CoverageOptions o;
  o.margin_db = 1.0;
  o.cell_m = 10.0;
  return o;
}

}  // namespace

// The rollout property: in its model the improved flight is never slower than the route's, the
// follower flies the returned route exactly as the rollout did, and on the paper's scenario it
// does find faster flights.
TEST(Rollout, NeverSlowerThanTheRouteAndFlownAsDecided) {
  for (int K : {10, 25}) {
    const auto p = params(K);
    const env::World w(p);
    const Coverage cov(w, coverage_options());
    const auto hp = planner(w, cov);
    double gained = 0;
    for (int i = 0; i < 3; ++i) {
      const auto real = env::make_realization(p, w.city, i);
      const Route route = route_of(hp.plan(real.start));
      const auto base = fly_los_only(w, real.start, route);
      RolloutStats st;
      const Route out = rollout_route(w, LosStart{real.start, {}, 0}, route, {}, NAN, &st);
      const auto f = fly_los_only(w, real.start, out);
      EXPECT_NEAR(st.base_s, base.mission_time_s, 1e-9) << "K " << K << " run " << i;
      EXPECT_NEAR(st.improved_s, f.mission_time_s, 1e-6) << "K " << K << " run " << i;
      EXPECT_LE(f.mission_time_s, base.mission_time_s + 1e-9) << "K " << K << " run " << i;
      EXPECT_EQ(f.served_count, K);
      EXPECT_EQ(f.steps, st.steps);
      EXPECT_GT(st.plays, st.steps);
      gained += base.mission_time_s - f.mission_time_s;
      if (f.mission_time_s < base.mission_time_s - 1e-9) {
        EXPECT_GT(st.changed, 0);
      }
    }
    EXPECT_GT(gained, 0.5) << "K " << K << ": the rollout found nothing faster in 3 runs";
  }
}

// From a mission under way it plans the rest only, with the same property.
TEST(Rollout, FromAStateUnderWay) {
  const auto p = params(25);
  const env::World w(p);
  const Coverage cov(w, coverage_options());
  const auto hp = planner(w, cov);
  const auto real = env::make_realization(p, w.city, 1);
  const Route route = route_of(hp.plan(real.start));
  const auto part = fly_los_only(w, real.start, route, static_cast<int>(route.size()) / 2);
  ASSERT_TRUE(part.stopped);
  const LosStart from{part.position, part.served, part.steps};
  const Route rest(route.begin() + static_cast<std::ptrdiff_t>(route.size()) / 2 + 1, route.end());
  const auto base = fly_los_only(w, from, rest);
  RolloutStats st;
  const Route out = rollout_route(w, from, rest, {}, NAN, &st);
  const auto f = fly_los_only(w, from, out);
  EXPECT_EQ(f.served_count, 25);
  EXPECT_LE(f.mission_time_s, base.mission_time_s + 1e-9);
  EXPECT_NEAR(st.improved_s, f.mission_time_s, 1e-6);
  EXPECT_LT(f.steps + part.steps, p.mission.max_steps);
}

// With a wake margin the decisions are made in a model where GTs wake only that far above
// rho_th: replayed there the flight takes what the rollout said, and it is no slower there than
// the route; in the true los_only model every GT is served no later, so the flight is no slower
// than the model's. Under rician fading the re-inserted hover points and fallbacks catch the
// GTs left asleep: every sampled flight of the route completes.
TEST(Rollout, WakeMarginModelAndFallbacksUnderFading) {
  auto p = params(10);
  const env::World w(p);
  const Coverage cov(w, coverage_options());
  const auto hp = planner(w, cov);
  auto pm = p;
  pm.channel.snr_threshold_db += 1.0;
  const env::World wm(pm, city::City(w.city));
  RolloutOptions o;
  o.wake_margin_db = 1.0;
  auto pr = params(10, scenario::Fading::kRician);
  const env::World wr(pr, city::City(w.city));
  for (int i = 0; i < 3; ++i) {
    const auto real = env::make_realization(p, w.city, i);
    const Route route = route_of(hp.plan(real.start));
    RolloutStats st;
    const Route out = rollout_route(w, LosStart{real.start, {}, 0}, route, o, NAN, &st);
    const auto in_model = fly_los_only(wm, real.start, out);
    EXPECT_NEAR(in_model.mission_time_s, st.improved_s, 1e-6) << "run " << i;
    EXPECT_NEAR(fly_los_only(wm, real.start, route).mission_time_s, st.base_s, 1e-9);
    EXPECT_LE(st.improved_s, st.base_s + 1e-9);
    const auto los = fly_los_only(w, real.start, out);
    EXPECT_EQ(los.served_count, 10);
    for (size_t s = 0; s < los.served_by_step.size() && s < in_model.served_by_step.size(); ++s)
      EXPECT_GE(los.served_by_step[s], in_model.served_by_step[s]) << "run " << i << " step " << s;
    env::Env e(wr.params, wr.city, wr.model);
    for (int s = 0; s < 8; ++s) {
      env::Realization r = real;
      r.fading_seed = 1000 + s;
      const auto res = env::rollout(e, r, follow_route(out));
      EXPECT_TRUE(res.metrics.success) << "run " << i << ", fading " << s;
    }
  }
}

TEST(Rollout, OptionsAreChecked) {
  const auto p = params(3);
  const env::World w(p);
  RolloutOptions o;
  o.wake_margin_db = -1;
  try {
    rollout_route(w, LosStart{{500, 500, 100}, {}, 0}, {}, o);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("wake_margin_db"), std::string::npos) << e.what();
  }
  o = {};
  o.short_step = 2;
  EXPECT_THROW(rollout_route(w, LosStart{{500, 500, 100}, {}, 0}, {}, o), std::invalid_argument);
}
