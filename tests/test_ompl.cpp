#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <memory>
#include <vector>

#include "tdctm/harness/solver.hpp"
#include "tdctm/scenario/load.hpp"

using namespace tdctm;
using namespace tdctm::harness;

namespace {

std::vector<Vec3> route_points(const Episode& ep) {
  std::vector<Vec3> out;
  for (const auto& w : ep.info["route"]) {
    const auto& p = w["position"];
    out.push_back({p[0].get<double>(), p[1].get<double>(), p[2].get<double>()});
  }
  return out;
}

// Segments of start -> route that meet a building box (closed boxes, margin 0).
int segments_hitting_buildings(const city::City& c, const Vec3& start,
                               const std::vector<Vec3>& route) {
  int hits = 0;
  Vec3 prev = start;
  for (const auto& q : route) {
    for (const auto& b : c.buildings()) hits += city::segment_hits_box(prev, q, b);
    prev = q;
  }
  return hits;
}

// A city cut in two by a 400 m wall (above the flight band) with one 40 m gap: no straight
// segment reaches the north GTs from the south, so their legs need OMPL.
std::unique_ptr<env::World> walled_world(scenario::Params& p) {
  p.gts.count = 3;
  p.channel.fading = scenario::Fading::kLosOnly;
  std::vector<city::Building> b = {{0, 480, 600, 520, 400}, {640, 480, 1000, 520, 400}};
  return std::make_unique<env::World>(p,
                                      city::City(1000.0, b, {{200, 200}, {200, 800}, {800, 800}}));
}

}  // namespace

TEST(OmplSolver, OptionsAreSettableByNameAndChecked) {
  auto s = registry().create({"ompl",
                              {{"planner", "bitstar"},
                               {"leg_time_s", "0.05"},
                               {"margin_m", "3"},
                               {"snr_margin_db", "2"},
                               {"straight", "false"}}});
  const auto j = s->options().to_json();
  EXPECT_EQ(j["planner"], "bitstar");
  EXPECT_DOUBLE_EQ(j["margin_m"].get<double>(), 3.0);
  EXPECT_THROW(registry().create({"ompl", {{"planner", "prm"}}}), OptionError);
  EXPECT_THROW(registry().create({"ompl", {{"leg_time_s", "0"}}}), OptionError);
  EXPECT_THROW(registry().create({"ompl", {{"no_such", "1"}}}), OptionError);
  const auto caps = s->capabilities();
  EXPECT_TRUE(caps.uses_city_map);
  EXPECT_TRUE(caps.handles_tall_buildings);
}

TEST(OmplSolver, LegsThroughAWallGapAvoidTheBuildings) {
  for (const char* planner : {"rrtstar", "informed_rrtstar", "bitstar"}) {
    auto p = scenario::load_scenario("");
    const auto w = walled_world(p);
    auto s = registry().create({"ompl", {{"planner", planner}}});
    const auto sum = s->prepare(*w, Budget());
    ASSERT_EQ(sum.status, Status::kSolved) << sum.message;
    env::Realization real;
    real.start = {200, 300, 100};
    const auto ep = s->episode(*w, real);
    EXPECT_GE(ep.info["ompl_legs"].get<int>(), 1) << planner;
    EXPECT_EQ(ep.info["failed_legs"].get<int>(), 0) << planner;
    const auto route = route_points(ep);
    EXPECT_EQ(segments_hitting_buildings(w->city, real.start, route), 0) << planner;
    // Through the gap, not over the wall (the wall is above the band).
    bool through_gap = false;
    Vec3 prev = real.start;
    for (const auto& q : route) {
      if ((prev.y - 500) * (q.y - 500) < 0) {
        const double x = prev.x + (500 - prev.y) / (q.y - prev.y) * (q.x - prev.x);
        through_gap = through_gap || (x > 600 && x < 640);
      }
      prev = q;
    }
    EXPECT_TRUE(through_gap) << planner;
    env::Env e(w->params, w->city, w->model);
    const auto res = env::rollout(e, real, ep.policy);
    EXPECT_TRUE(res.metrics.success) << planner;
    EXPECT_EQ(res.metrics.violations, 0) << planner;
    std::printf("%s: route %.0f m, mission %.1f s, plan %.3f s\n", planner,
                ep.info["route_length_m"].get<double>(), res.metrics.mission_time_s, ep.plan_s);
  }
}

TEST(OmplSolver, AvoidsTheBuildingsOfTheHighRisePreset) {
  auto p = scenario::load_scenario("");
  scenario::apply_preset(p, "high-rise");
  p.channel.fading = scenario::Fading::kLosOnly;
  const env::World w(p);
  int tall = 0;
  for (const auto& b : w.city.buildings()) tall += b.h >= p.uav.z_min_m;
  ASSERT_GT(tall, 50);  // buildings do rise into the flight band
  auto s = registry().create({"ompl", {}});
  ASSERT_NE(s->prepare(w, Budget()).status, Status::kFailed);
  env::Env e(w.params, w.city, w.model);
  int ompl_legs = 0;
  for (int r = 0; r < 4; ++r) {
    const auto real = env::make_realization(p, w.city, r);
    const auto ep = s->episode(w, real);
    ompl_legs += ep.info["ompl_legs"].get<int>();
    EXPECT_EQ(segments_hitting_buildings(w.city, real.start, route_points(ep)), 0) << r;
    const auto res = env::rollout(e, real, ep.policy);
    EXPECT_TRUE(res.metrics.success) << r;
    EXPECT_EQ(res.metrics.violations, 0) << r;
    EXPECT_EQ(ep.info["planned"]["served"].get<int>(), p.gts.count) << r;
  }
  EXPECT_GT(ompl_legs, 0);
}

TEST(OmplSolver, StraightInAnEmptyCity) {
  auto p = scenario::load_scenario("");
  p.gts.count = 12;
  p.channel.fading = scenario::Fading::kLosOnly;
  std::vector<Vec2> gts;
  for (int k = 0; k < 12; ++k) gts.push_back({80.0 + 70 * k, 900.0 - 65 * k});
  const env::World w(p, city::City(1000.0, {}, gts));
  const auto real = env::make_realization(p, w.city, 0);
  // With the shortcut: every leg is the straight segment to its hover point.
  {
    auto s = registry().create({"ompl", {}});
    s->prepare(w, Budget());
    const auto ep = s->episode(w, real);
    for (const auto& l : ep.info["legs"]) EXPECT_EQ(l["method"], "straight");
    EXPECT_EQ(ep.info["ompl_legs"].get<int>(), 0);
  }
  // Without it, OMPL plans every leg, and each comes out as one straight segment, about as
  // long as the distance to the nearest node of the goal region.
  {
    auto s = registry().create({"ompl", {{"straight", "false"}}});
    s->prepare(w, Budget());
    const auto ep = s->episode(w, real);
    EXPECT_GT(ep.info["ompl_legs"].get<int>(), 0);
    for (const auto& l : ep.info["legs"]) {
      EXPECT_EQ(l["method"], "ompl");
      EXPECT_LE(l["length_m"].get<double>(), 1.1 * l["nearest_goal_m"].get<double>());
    }
    // Hover waypoints only: no intermediate corner in any leg.
    size_t hover_wps = 0;
    for (const auto& wp : ep.info["route"]) hover_wps += !wp["gts"].empty();
    EXPECT_EQ(hover_wps, ep.info["route"].size());
    env::Env e(w.params, w.city, w.model);
    EXPECT_TRUE(env::rollout(e, real, ep.policy).metrics.success);
  }
}

TEST(OmplSolver, ServesEveryGtAndBeatsAcoOnTheDefaultScenario) {
  auto p = scenario::load_scenario("");
  p.channel.fading = scenario::Fading::kLosOnly;
  const env::World w(p);
  auto ompl = registry().create({"ompl", {}});
  auto aco = registry().create({"aco", {}});
  ompl->prepare(w, Budget());
  aco->prepare(w, Budget());
  env::Env e(w.params, w.city, w.model);
  double t_ompl = 0, t_aco = 0, plan_ompl = 0, plan_aco = 0;
  const int n = 8;
  for (int r = 0; r < n; ++r) {
    const auto real = env::make_realization(p, w.city, r);
    const auto eo = ompl->episode(w, real);
    const auto mo = env::rollout(e, real, eo.policy).metrics;
    EXPECT_TRUE(mo.success) << r;
    EXPECT_EQ(mo.served, p.gts.count) << r;
    EXPECT_EQ(mo.violations, 0) << r;
    // The planner's own los_only prediction is what the environment does.
    EXPECT_NEAR(eo.info["planned"]["mission_time_s"].get<double>(), mo.mission_time_s, 1e-9);
    const auto ea = aco->episode(w, real);
    const auto ma = env::rollout(e, real, ea.policy).metrics;
    EXPECT_TRUE(ma.success);
    t_ompl += mo.mission_time_s / n, t_aco += ma.mission_time_s / n;
    plan_ompl += eo.plan_s / n, plan_aco += ea.plan_s / n;
  }
  std::printf(
      "los_only, %d realizations: mission time ompl %.1f s, aco %.1f s; planning "
      "ompl %.3f s, aco %.3f s per realization\n",
      n, t_ompl, t_aco, plan_ompl, plan_aco);
  EXPECT_LT(t_ompl, t_aco);
}

TEST(OmplSolver, SurvivesRicianFading) {
  // The environment scores with fading; the plan (made in the los_only model with a 1 dB
  // margin and fallback waypoints) still serves everyone and stays close to its prediction.
  auto p = scenario::load_scenario("");
  const env::World w(p);
  auto ompl = registry().create({"ompl", {}});
  ompl->prepare(w, Budget());
  env::Env e(w.params, w.city, w.model);
  double planned = 0, flown = 0;
  const int n = 8;
  for (int r = 0; r < n; ++r) {
    const auto real = env::make_realization(p, w.city, r);
    const auto ep = ompl->episode(w, real);
    const auto m = env::rollout(e, real, ep.policy).metrics;
    EXPECT_TRUE(m.success) << r;
    EXPECT_EQ(m.violations, 0) << r;
    planned += ep.info["planned"]["mission_time_s"].get<double>() / n;
    flown += m.mission_time_s / n;
  }
  std::printf("rician, %d realizations: planned (los_only) %.1f s, flown %.1f s\n", n, planned,
              flown);
  EXPECT_LT(flown, 1.1 * planned);
}

TEST(OmplSolver, ReplanningChangesNothingInLosOnlyAndGainsWithFading) {
  // In the los_only mode the flight is its prediction, so nothing triggers a replan; with
  // fading (K = 10, where the gain is largest: docs/planners.md) the replanning follower is
  // faster on average over the same realizations, and never fails.
  for (const auto fading : {scenario::Fading::kLosOnly, scenario::Fading::kRician}) {
    auto p = scenario::load_scenario("");
    p.gts.count = 10;
    p.channel.fading = fading;
    const env::World w(p);
    auto with = registry().create({"ompl", {}});
    auto without = registry().create({"ompl", {{"replan", "false"}}});
    with->prepare(w, Budget());
    without->prepare(w, Budget());
    env::Env e(w.params, w.city, w.model);
    double t_with = 0, t_without = 0;
    int differ = 0;
    const int n = 10;
    for (int r = 0; r < n; ++r) {
      const auto real = env::make_realization(p, w.city, r);
      const auto a = env::rollout(e, real, with->episode(w, real).policy).metrics;
      const auto b = env::rollout(e, real, without->episode(w, real).policy).metrics;
      EXPECT_TRUE(a.success) << r;
      EXPECT_EQ(a.violations, 0) << r;
      t_with += a.mission_time_s / n, t_without += b.mission_time_s / n;
      differ += a.mission_time_s != b.mission_time_s;
    }
    if (fading == scenario::Fading::kLosOnly) {
      EXPECT_EQ(differ, 0);
    } else {
      std::printf("rician K = 10, %d realizations: %.1f s replanning, %.1f s without\n", n,
                  t_with, t_without);
      EXPECT_GT(differ, 0);
      EXPECT_LT(t_with, t_without);
    }
  }
}

TEST(OmplSolver, FadingChoiceAmongAlternativesOnlyWithFadingAndNeverFails) {
  // `alternatives`: with rician fading the route flown is the one of least mean time over
  // sampled fading flights among the hover plan's best plans (recorded in the run's info); in
  // the los_only mode the option is off (identical runs); with fading every run succeeds, and
  // the choice does not make the 10 realizations slower on average than the los_only best.
  for (const auto fading : {scenario::Fading::kLosOnly, scenario::Fading::kRician}) {
    auto p = scenario::load_scenario("");
    p.gts.count = 10;
    p.channel.fading = fading;
    const env::World w(p);
    auto with = registry().create({"ompl", {{"alternatives", "8"}}});
    auto without = registry().create({"ompl", {{"alternatives", "0"}}});
    with->prepare(w, Budget());
    without->prepare(w, Budget());
    env::Env e(w.params, w.city, w.model);
    double t_with = 0, t_without = 0;
    int differ = 0, picked_other = 0;
    const int n = 10;
    for (int r = 0; r < n; ++r) {
      const auto real = env::make_realization(p, w.city, r);
      const auto ep = with->episode(w, real);
      const auto a = env::rollout(e, real, ep.policy).metrics;
      const auto b = env::rollout(e, real, without->episode(w, real).policy).metrics;
      EXPECT_TRUE(a.success) << r;
      EXPECT_EQ(a.violations, 0) << r;
      t_with += a.mission_time_s / n, t_without += b.mission_time_s / n;
      differ += a.mission_time_s != b.mission_time_s;
      const auto& c = ep.info["fading_choice"];
      if (fading == scenario::Fading::kLosOnly) {
        EXPECT_TRUE(c.is_null());
      } else {
        ASSERT_TRUE(c.is_object());
        EXPECT_GE(c["alternatives"].get<int>(), 2) << r;
        EXPECT_GE(c["picked"].get<int>(), 0) << r;  // the first alternative, or another
        picked_other += c["picked"].get<int>() > 0;
      }
    }
    if (fading == scenario::Fading::kLosOnly) {
      EXPECT_EQ(differ, 0);
    } else {
      std::printf("rician K = 10, %d realizations: %.1f s with the choice, %.1f s without; "
                  "another plan than the los_only best at %d starts\n",
                  n, t_with, t_without, picked_other);
      EXPECT_GT(picked_other, 0);
      EXPECT_LT(t_with, t_without + 1.0);
    }
  }
}

TEST(OmplSolver, LandingFlownKeepsTheFasterOfTheRoutesWithAndWithoutLandingPoints) {
  // landing=flown builds each plan's route with and without landing points and keeps the one
  // whose los_only flight is faster; in the los_only mode the flight is that prediction (no
  // replan, no fading choice), so every run takes the lesser of landing=false and
  // landing=true's times, and the two differ somewhere (the option does something).
  auto p = scenario::load_scenario("");
  p.gts.count = 10;
  p.channel.fading = scenario::Fading::kLosOnly;
  const env::World w(p);
  std::vector<std::unique_ptr<Solver>> s;
  for (const char* v : {"false", "true", "flown"}) {
    s.push_back(registry().create({"ompl", {{"landing", v}, {"rollout", "false"}}}));
    s.back()->prepare(w, Budget());
  }
  EXPECT_THROW(registry().create({"ompl", {{"landing", "sometimes"}}}), OptionError);
  env::Env e(w.params, w.city, w.model);
  int differ = 0, landed_faster = 0;
  for (int r = 0; r < 8; ++r) {
    const auto real = env::make_realization(p, w.city, r);
    double t[3];
    for (int i = 0; i < 3; ++i) {
      const auto m = env::rollout(e, real, s[i]->episode(w, real).policy).metrics;
      ASSERT_TRUE(m.success) << r << " " << i;
      t[i] = m.mission_time_s;
    }
    EXPECT_DOUBLE_EQ(t[2], std::min(t[0], t[1])) << r;
    differ += t[0] != t[1];
    landed_faster += t[1] < t[0];
  }
  EXPECT_GT(differ, 0);
  EXPECT_GT(landed_faster, 0);
}

TEST(OmplSolver, RolloutKeepsAnImprovedRouteOnlyWhenItFliesFaster) {
  // rollout (plan/rollout.hpp) replaces the route when its flights are faster: in the los_only
  // mode its los_only flight, which is then the mission, so no run is slower than with
  // rollout=false and some are faster; with rician fading it is judged by the mean of sampled
  // fading flights, recorded in the run's info.
  EXPECT_THROW(registry().create({"ompl", {{"rollout", "sometimes"}}}), OptionError);
  EXPECT_THROW(registry().create({"ompl", {{"rollout_margin_db", "-1"}}}), OptionError);
  for (auto fading : {scenario::Fading::kLosOnly, scenario::Fading::kRician}) {
    auto p = scenario::load_scenario("");
    p.gts.count = 10;
    p.channel.fading = fading;
    const env::World w(p);
    auto on = registry().create({"ompl", {}}), off = registry().create({"ompl", {{"rollout", "false"}}});
    on->prepare(w, Budget());
    off->prepare(w, Budget());
    env::Env e(w.params, w.city, w.model);
    int kept = 0, faster = 0;
    for (int r = 0; r < 6; ++r) {
      const auto real = env::make_realization(p, w.city, r);
      const auto ep = on->episode(w, real);
      const auto& ro = ep.info["rollout"];
      ASSERT_TRUE(ro.is_object()) << r;
      const bool rician = fading == scenario::Fading::kRician;
      const char* a = rician ? "mean_improved_s" : "los_improved_s";
      const char* b = rician ? "mean_route_s" : "los_route_s";
      if (ro["kept"].get<bool>()) {
        ++kept;
        EXPECT_LT(ro[a].get<double>(), ro[b].get<double>()) << r;
      }
      const auto m = env::rollout(e, real, ep.policy).metrics;
      ASSERT_TRUE(m.success) << r;
      if (!rician) {
        const auto m_off = env::rollout(e, real, off->episode(w, real).policy).metrics;
        EXPECT_LE(m.mission_time_s, m_off.mission_time_s + 1e-9) << r;
        EXPECT_NEAR(m.mission_time_s, ro["kept"].get<bool>() ? ro[a].get<double>() : ro[b].get<double>(), 1e-6);
        faster += m.mission_time_s < m_off.mission_time_s - 1e-9;
      }
    }
    EXPECT_GT(kept, 0) << static_cast<int>(fading);
    if (fading == scenario::Fading::kLosOnly) EXPECT_GT(faster, 0);
  }
}

TEST(OmplRefined, NeverSlowerThanOmplAndFasterThanAcoInLosOnly) {
  auto p = scenario::load_scenario("");
  p.channel.fading = scenario::Fading::kLosOnly;
  const env::World w(p);
  auto run = [&](const std::string& name, int i) {
    auto s = harness::registry().create({name, {}});
    s->prepare(w, harness::Budget());
    env::Env e(w.params, w.city, w.model);
    const auto real = env::make_realization(p, w.city, i);
    const auto ep = s->episode(w, real);
    const auto m = env::rollout(e, real, ep.policy).metrics;
    EXPECT_TRUE(m.success) << name << " " << i;
    return m.mission_time_s;
  };
  for (const char* name : {"ompl+ipopt", "ompl+nlopt", "ompl+ceres"})
    for (int i = 0; i < 4; ++i) {
      const double refined = run(name, i), plain = run("ompl", i), aco = run("aco", i);
      EXPECT_LE(refined, plain + 1e-9) << name << " realization " << i;
      EXPECT_LT(refined, aco) << name << " realization " << i;
    }
}
