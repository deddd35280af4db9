// The propulsion energy of a mission (Zeng, Xu & Zhang 2019, eq. (12); scenario [energy]).
#include <gtest/gtest.h>

#include <cmath>

#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/harness/solver.hpp"
#include "tdctm/scenario/load.hpp"
#include "tdctm/util/rng.hpp"

using namespace tdctm;

TEST(Energy, PowerMatchesHandComputedValuesOfZengsTableI) {
  const scenario::EnergyParams e;
  // V = 0: P0 + Pi.
  EXPECT_DOUBLE_EQ(env::propulsion_power_w(e, 0.0), 79.86 + 88.63);
  // V = v_max = 20 m/s, by hand: blade 79.86 (1 + 3 400 / 14400) = 86.515, induced
  // 88.63 (sqrt(1 + 20^4 / (4 4.03^4)) - 400 / (2 4.03^2))^(1/2) = 17.844, parasite
  // 0.5 0.6 1.225 0.05 0.503 8000 = 73.941: 178.300 W.
  EXPECT_NEAR(env::propulsion_power_w(e, 20.0), 178.30026668719796, 1e-9);
  // The minimum-power speed (Zeng: about 10.2 m/s, 126 W) and the maximum-range speed
  // (least energy per metre, about 18.3 m/s): well above 0, so "as fast as possible" and
  // "least energy" are different objectives.
  double v_mp = 0, p_mp = 1e300, v_mr = 0, e_mr = 1e300;
  for (int i = 1; i <= 30000; ++i) {
    const double v = i / 1000.0, p = env::propulsion_power_w(e, v);
    if (p < p_mp) p_mp = p, v_mp = v;
    if (p / v < e_mr) e_mr = p / v, v_mr = v;
  }
  EXPECT_NEAR(v_mp, 10.213, 0.002);
  EXPECT_NEAR(p_mp, 126.007, 0.001);
  EXPECT_NEAR(v_mr, 18.295, 0.002);
}

TEST(Energy, StepEnergyIsFlightThenHoverPlusClimb) {
  const scenario::EnergyParams e;
  const double p0 = env::propulsion_power_w(e, 0.0), p20 = env::propulsion_power_w(e, 20.0);
  EXPECT_DOUBLE_EQ(env::step_energy_j(e, 50.0, 0.0, 2.5, 1.5), p20 * 2.5 + p0 * 1.5);
  EXPECT_DOUBLE_EQ(env::step_energy_j(e, 0.0, 10.0, 2.5, 0.0), p0 * 2.5 + 20.0 * 10.0);
  EXPECT_DOUBLE_EQ(env::step_energy_j(e, 0.0, -10.0, 2.5, 0.0), p0 * 2.5);  // nothing recovered
}

TEST(Energy, ARunsEnergyIsTheSumOfItsSteps) {
  auto p = scenario::load_scenario("");
  p.gts.count = 10;
  const env::World w(p);
  env::Env e(w.params, w.city, w.model);
  util::Rng rng(3);
  e.reset(env::make_realization(p, w.city, 0));
  double sum = 0;
  Vec3 prev = e.position();
  while (!e.done()) {
    const env::Action a{rng.uniform(0, 20), rng.uniform(0, 3.14159), rng.uniform(0, 6.28318)};
    const auto& s = e.step(a);
    const Vec3 q = s.position;
    EXPECT_NEAR(s.energy_j,
                env::step_energy_j(p.energy, std::hypot(q.x - prev.x, q.y - prev.y), q.z - prev.z,
                                   p.uav.flight_time_s, s.hover_s),
                1e-9 * s.energy_j);
    sum += s.energy_j;
    prev = q;
  }
  EXPECT_NEAR(e.metrics().energy_j, sum, 1e-9 * sum);
  EXPECT_GT(sum, 0);
  // A rollout's trajectory carries the energy so far.
  const auto r = env::rollout(e, env::make_realization(p, w.city, 1),
                              [](const env::Env&) { return env::Action{20, 1.5707963, 0.5}; });
  EXPECT_EQ(r.trajectory.back().energy_j, r.metrics.energy_j);
}

TEST(Energy, ScenarioKeysAreReadCheckedAndHashed) {
  const auto p = scenario::parse_scenario("[energy]\nweight_n = 30.0\n", "e.toml");
  EXPECT_EQ(p.energy.weight_n, 30.0);
  const auto base = scenario::load_scenario("");
  EXPECT_NE(scenario::scenario_hash(p), scenario::scenario_hash(base));
  EXPECT_EQ(scenario::world_hash(p), scenario::world_hash(base));  // accounting, not the MDP
  try {
    scenario::parse_scenario("[energy]\nrotor_area_m2 = -1.0\n", "bad.toml");
    FAIL() << "accepted a negative rotor area";
  } catch (const scenario::ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("energy.rotor_area_m2"), std::string::npos) << e.what();
  }
  try {
    scenario::parse_scenario("[energy]\nrotor_radius = 1.0\n", "bad.toml");
    FAIL() << "accepted an unknown key";
  } catch (const scenario::ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("energy.rotor_radius"), std::string::npos) << e.what();
  }
}

TEST(Energy, TheEnergyObjectiveTradesTimeForEnergy) {
  // ompl:objective=energy flies at the speed of least energy per metre and prices hover at
  // P(0): over the same realizations it uses no more energy than the time objective, and the
  // time objective is no slower (los_only, so both are deterministic). At K = 25: at K = 10
  // the time objective's landing points (ompl's default) save steps enough
  // that its energy is no higher than the energy objective's (16.09 against 16.24 kJ over
  // these 6 realizations; docs/energy.md).
  harness::CompareConfig cfg;
  auto p = scenario::load_scenario("");
  p.gts.count = 25;
  p.channel.fading = scenario::Fading::kLosOnly;
  cfg.scenarios = {p};
  cfg.scenario_labels = {"K=25"};
  cfg.solvers = harness::parse_solver_list("ompl,ompl:objective=energy");
  cfg.realizations = 6;
  cfg.jobs = 2;
  cfg.progress = false;
  const auto r = harness::run_compare(cfg);
  ASSERT_EQ(r.summary.size(), 2u);
  const auto& t = r.summary[0];
  const auto& e = r.summary[1];
  EXPECT_EQ(t.successes, 6);
  EXPECT_EQ(e.successes, 6);
  EXPECT_LT(e.energy_mean, t.energy_mean);
  EXPECT_LE(t.time_mean, e.time_mean);
  // Its steps are flown at the cruise speed: never faster than the speed of least energy per
  // metre (18.3 m/s with Zeng's values).
  for (const auto& x : r.runs) {
    if (x.solver != 1) continue;
    for (size_t i = 1; i < x.trajectory.size(); ++i)
      EXPECT_LE(dist(x.trajectory[i - 1].position, x.trajectory[i].position),
                18.4 * p.uav.flight_time_s);
  }
}
