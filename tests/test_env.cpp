#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "tdctm/env/env.hpp"
#include "tdctm/scenario/load.hpp"

using namespace tdctm;
constexpr double kPi = std::numbers::pi;

namespace {
struct World {
  scenario::Params p;
  city::City city;
  channel::ChannelModel model;
  World(scenario::Params pp, city::City c) : p(pp), city(std::move(c)), model(p, city) {}
};

scenario::Params los_only_params(int k) {
  auto p = scenario::load_scenario("");
  p.channel.fading = scenario::Fading::kLosOnly;
  p.gts.count = k;
  return p;
}

// Hover time of one GT at distance d in los_only mode, by hand from docs/model.md section 4 and 5.
double hand_hover(double d) {
  const double pl = 20 * std::log10(d) + 20 * std::log10(2e9) +
                    20 * std::log10(4 * kPi / 299792458.0) + 0.1;
  const double rho1 = std::pow(10.0, (10.0 - pl + 75.0) / 10.0);
  const double rho2 = 12 * rho1;  // |a_k|^2 = N_t
  return 20e6 / (5e6 * std::log2(1 + rho2));
}
}  // namespace

TEST(Env, HandWorkedThreeStepEpisode) {
  World w(los_only_params(2), city::City(1000.0, {}, {{100, 100}, {100, 300}}));
  env::Env e(w.p, w.city, w.model);
  env::Realization r{0, {100, 100, 100}, 1};
  e.reset(r);
  ASSERT_EQ(e.state_dim(), 8);
  // Step 1: hover in place; GT 0 (100 m below) wakes, GT 1 (223.6 m) does not.
  auto s = e.step({0, 0, 0});
  ASSERT_TRUE(s.moved);
  ASSERT_EQ(s.woken.size(), 1u);
  EXPECT_EQ(s.woken[0], 0);
  const double h1 = hand_hover(100.0);
  EXPECT_NEAR(s.hover_s, h1, 1e-9);
  EXPECT_NEAR(s.duration_s, 2.5 + h1, 1e-9);
  const double z1 = 10.0 - h1;  // K_n kappa_cov - kappa_dis (= hover time)
  EXPECT_NEAR(s.zeta, z1, 1e-9);
  EXPECT_NEAR(s.reward, 2 / (1 + std::exp(-z1 / 20.0)) - 1, 1e-12);
  EXPECT_FALSE(s.done);
  auto o = e.observation();
  EXPECT_EQ(o[0], 1.0f);  // b_0
  EXPECT_EQ(o[1], 0.0f);  // b_1
  EXPECT_EQ(o[2], 1.0f);  // c_0
  EXPECT_EQ(o[3], 0.0f);  // c_1
  EXPECT_FLOAT_EQ(o[4], 0.1f);
  EXPECT_FLOAT_EQ(o[6], 100.0f / 125.0f);
  EXPECT_FLOAT_EQ(o[7], static_cast<float>(z1 / 20.0));
  // Step 2: straight up by 50 m leaves the band (z_max = 125): cancelled, penalised.
  s = e.step({20, 0, 0});
  EXPECT_FALSE(s.moved);
  EXPECT_EQ(s.woken.size(), 0u);
  EXPECT_EQ(s.position, (Vec3{100, 100, 100}));
  const double z2 = z1 - 2.0 - 10.0;
  EXPECT_NEAR(s.zeta, z2, 1e-9);
  EXPECT_NEAR(s.reward, std::tanh(z2 / 40.0), 1e-12);
  // Step 3: 50 m along +y; GT 1 is now 180.3 m away and wakes: the mission is complete.
  s = e.step({20, kPi / 2, kPi / 2});
  ASSERT_TRUE(s.moved);
  EXPECT_NEAR(s.position.y, 150.0, 1e-9);
  ASSERT_EQ(s.woken.size(), 1u);
  EXPECT_EQ(s.woken[0], 1);
  const double h3 = hand_hover(std::sqrt(150.0 * 150.0 + 100.0 * 100.0));
  EXPECT_NEAR(s.hover_s, h3, 1e-9);
  const double z3 = z2 + 10.0 - h3;
  EXPECT_NEAR(s.zeta, z3, 1e-9);
  // Completion bonus N_max - n = 197.
  EXPECT_NEAR(s.reward, std::tanh(z3 / 40.0) + 197.0, 1e-9);
  EXPECT_TRUE(s.done);
  EXPECT_TRUE(s.success);
  const auto& m = e.metrics();
  EXPECT_TRUE(m.success);
  EXPECT_EQ(m.steps, 3);
  EXPECT_EQ(m.violations, 1);
  EXPECT_EQ(m.served, 2);
  EXPECT_NEAR(m.flight_distance_m, 50.0, 1e-9);
  EXPECT_NEAR(m.mission_time_s, 3 * 2.5 + h1 + h3, 1e-9);
  EXPECT_NEAR(m.hover_time_s, h1 + h3, 1e-9);
  EXPECT_THROW(e.step({0, 0, 0}), std::logic_error);
}

TEST(Env, BoundaryAndBuildingsCancelTheMove) {
  World w(los_only_params(1), city::City(1000.0, {{400, 400, 600, 600, 150}}, {{900, 900}}));
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {10, 500, 100}, 1});
  auto s = e.step({20, kPi / 2, kPi});  // towards -x: leaves the area
  EXPECT_FALSE(s.moved);
  EXPECT_EQ(e.metrics().violations, 1);
  EXPECT_NEAR(s.zeta, -2.0 - 10.0, 1e-12);
  e.reset({0, {380, 500, 100}, 1});
  s = e.step({20, kPi / 2, 0});  // 50 m towards +x ends inside the 150 m building
  EXPECT_FALSE(s.moved);
  s = e.step({8, kPi / 2, 0});  // 20 m: stops at the wall x = 400 (closed box): cancelled
  EXPECT_FALSE(s.moved);
  s = e.step({0, 0, 0});  // v = 0 is not a violation
  EXPECT_TRUE(s.moved);
  EXPECT_EQ(e.metrics().violations, 2);
  // Out-of-range actions are clipped; theta is periodic.
  e.reset({0, {500, 200, 100}, 1});
  s = e.step({1e9, kPi / 2, -2 * kPi});  // v clipped to 20, theta = 0
  EXPECT_NEAR(s.position.x, 550.0, 1e-9);
  EXPECT_NEAR(s.position.y, 200.0, 1e-9);
  EXPECT_THROW(e.step({std::nan(""), 0, 0}), std::invalid_argument);
  EXPECT_THROW(e.step({1, 0, INFINITY}), std::invalid_argument);
}

// A step is one straight flight: a 50 m move whose landing point is clear but whose path
// crosses a 20 m wide tower is cancelled (README: docs/model.md checks only the landing point).
TEST(Env, AMoveThroughABuildingIsCancelled) {
  World w(los_only_params(1), city::City(1000.0, {{500, 400, 520, 600, 150}}, {{900, 900}}));
  env::Env e(w.p, w.city, w.model);
  EXPECT_TRUE(e.admissible({535, 500, 100}));  // the landing point alone is clear
  e.reset({0, {485, 500, 100}, 1});
  auto s = e.step({20, kPi / 2, 0});  // 485 -> 535 at 100 m: through the 150 m tower
  EXPECT_FALSE(s.moved);
  EXPECT_EQ(s.position.x, 485.0);
  EXPECT_EQ(e.metrics().violations, 1);
  EXPECT_EQ(e.metrics().flight_distance_m, 0.0);
  s = e.step({20, kPi / 2, kPi / 2});  // along the wall (+y), never touching it
  EXPECT_TRUE(s.moved);
  // Over a lower roof the same jump is fine; grazing the roof (closed box) is not.
  World low(los_only_params(1), city::City(1000.0, {{500, 400, 520, 600, 90}}, {{900, 900}}));
  env::Env f(low.p, low.city, low.model);
  f.reset({0, {485, 500, 100}, 1});
  EXPECT_TRUE(f.step({20, kPi / 2, 0}).moved);
  EXPECT_FALSE(f.admissible_move({485, 500, 95}, {535, 500, 85}));  // 88 m at the far edge of the 90 m roof
  EXPECT_FALSE(f.admissible_move({485, 500, 90}, {535, 500, 90}));  // level with the roof: touches it
  EXPECT_TRUE(f.admissible_move({485, 500, 90.001}, {535, 500, 90.001}));
  EXPECT_TRUE(f.admissible_move({485, 500, 100}, {485, 500, 100}));  // hovering
}

TEST(Env, GroupsSplitWhenMoreGtsWakeThanAntennas) {
  auto p = los_only_params(3);
  p.channel.antennas = 2;
  World w(p, city::City(1000.0, {}, {{500, 500}, {560, 500}, {500, 560}}));
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {520, 520, 100}, 1});
  const auto s = e.step({0, 0, 0});
  EXPECT_EQ(s.woken.size(), 3u);
  EXPECT_GE(s.groups, 2);
  EXPECT_TRUE(s.success);
  EXPECT_TRUE(std::isfinite(s.hover_s));
}

TEST(Env, ParallelChannelsAreNotZeroForcedTogether) {
  // Two GTs at the same spot have identical channels in los_only mode: one group would be
  // singular, so each gets its own.
  World w(los_only_params(2), city::City(1000.0, {}, {{500, 500}, {500, 500}}));
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  const auto s = e.step({0, 0, 0});
  EXPECT_EQ(s.groups, 2);
  EXPECT_NEAR(s.hover_s, 2 * hand_hover(100.0), 1e-9);
}

TEST(Env, WellSeparatedGtsShareOneGroup) {
  World w(los_only_params(3), city::City(1000.0, {}, {{400, 500}, {600, 500}, {500, 520}}));
  env::Env e(w.p, w.city, w.model);
  e.reset({0, {500, 500, 110}, 1});
  const auto s = e.step({0, 0, 0});
  EXPECT_EQ(s.woken.size(), 3u);
  EXPECT_EQ(s.groups, 1);
}

namespace {
std::vector<env::TrajectoryPoint> wander(const World& w, const env::Realization& r,
                                          env::Metrics* m) {
  env::Env e(w.p, w.city, w.model);
  int i = 0;
  auto res = env::rollout(e, r, [&](const env::Env&) {
    ++i;
    return env::Action{15.0 + (i % 5), kPi / 2 + 0.2 * std::sin(i), 0.37 * i};
  });
  *m = res.metrics;
  return res.trajectory;
}
}  // namespace

TEST(Env, SameSeedsSameRolloutDifferentFadingDifferent) {
  auto p = scenario::load_scenario("");
  World w(p, city::City(p));
  const auto r = env::make_realization(p, w.city, 3);
  EXPECT_EQ(r.start, env::make_realization(p, w.city, 3).start);
  EXPECT_NE(r.start, env::make_realization(p, w.city, 4).start);
  env::Metrics a, b, c;
  const auto ta = wander(w, r, &a), tb = wander(w, r, &b);
  ASSERT_EQ(ta.size(), tb.size());
  for (size_t i = 0; i < ta.size(); ++i) {
    EXPECT_EQ(ta[i].position, tb[i].position);
    EXPECT_EQ(ta[i].hover_s, tb[i].hover_s);  // bit for bit
  }
  EXPECT_EQ(a.mission_time_s, b.mission_time_s);
  EXPECT_GT(a.served, 0);
  auto r2 = r;
  r2.fading_seed ^= 1;
  wander(w, r2, &c);
  EXPECT_NE(a.hover_time_s, c.hover_time_s);
}

TEST(Env, ResetFromAStateUnderWayContinuesTheMission) {
  // The rician mission played to step 12, then resumed in a second Env from (position, served,
  // 12) with the same fading seed: the rest is the same step for step (fading is a function of
  // seed, step and GT), and the resumed metrics count from the resumption.
  auto p = scenario::load_scenario("");
  World w(p, city::City(p));
  const auto r = env::make_realization(p, w.city, 2);
  auto action = [](int i) { return env::Action{15.0 + (i % 5), kPi / 2 + 0.2 * std::sin(i), 0.37 * i}; };
  env::Env a(w.p, w.city, w.model), b(w.p, w.city, w.model);
  a.reset(r);
  int i = 0;
  while (!a.done() && i < 12) a.step(action(++i));
  ASSERT_FALSE(a.done());
  ASSERT_GT(a.served_count(), 0);
  const double time_at_12 = a.metrics().mission_time_s;
  std::vector<unsigned char> served(a.gt_count());
  for (int k = 0; k < a.gt_count(); ++k) served[k] = a.served(k);
  auto from = r;
  from.start = a.position();
  b.reset(from, served, 12);
  EXPECT_EQ(b.step_index(), 12);
  EXPECT_EQ(b.served_count(), a.served_count());
  EXPECT_EQ(b.metrics().mission_time_s, 0.0);
  for (int k = 0; k < a.gt_count(); ++k) EXPECT_EQ(b.served(k), a.served(k)) << k;
  while (!a.done()) {
    ++i;
    const auto& sa = a.step(action(i));
    const auto& sb = b.step(action(i));
    ASSERT_EQ(sa.position, sb.position) << "step " << i;
    ASSERT_EQ(sa.hover_s, sb.hover_s) << "step " << i;
    ASSERT_EQ(b.done(), a.done());
  }
  EXPECT_EQ(b.served_count(), a.served_count());
  EXPECT_EQ(b.metrics().steps, a.metrics().steps - 12);
  EXPECT_NEAR(b.metrics().mission_time_s, a.metrics().mission_time_s - time_at_12, 1e-9);
  // Every GT served already: done at once. Wrong sizes and step counts are refused by name.
  b.reset(from, std::vector<unsigned char>(a.gt_count(), 1), 5);
  EXPECT_TRUE(b.done());
  EXPECT_THROW(b.reset(from, std::vector<unsigned char>(3, 0), 0), std::invalid_argument);
  try {
    b.reset(from, served, p.mission.max_steps);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("steps done = 200"), std::string::npos) << e.what();
  }
}

TEST(Env, TrajectoryNamesEachServedGtOnceInTheStepThatServedIt) {
  auto p = scenario::load_scenario("");
  World w(p, city::City(p));
  env::Metrics m;
  const auto t = wander(w, env::make_realization(p, w.city, 3), &m);
  ASSERT_GT(m.served, 0);
  std::vector<int> seen(p.gts.count, 0);
  EXPECT_TRUE(t[0].woken.empty());
  for (size_t i = 1; i < t.size(); ++i) {
    EXPECT_EQ(static_cast<int>(t[i].woken.size()), t[i].served - t[i - 1].served) << i;
    EXPECT_EQ(t[i].woken.empty(), t[i].hover_s == 0) << i;
    for (int g : t[i].woken) {
      ASSERT_GE(g, 0);
      ASSERT_LT(g, p.gts.count);
      ++seen[g];
    }
  }
  int total = 0;
  for (int c : seen) {
    EXPECT_LE(c, 1);
    total += c;
  }
  EXPECT_EQ(total, m.served);
}

TEST(Env, StartsAreInsideTheFlightBand) {
  scenario::Overrides o;
  o.preset = "high-rise";
  const auto p = scenario::load_scenario("", o);
  const city::City c(p);
  const channel::ChannelModel m(p, c);
  env::Env e(p, c, m);
  for (int i = 0; i < 200; ++i) {
    const auto r = env::make_realization(p, c, i);
    EXPECT_TRUE(e.admissible(r.start)) << i;
  }
}
