// Belief and truth (docs/model.md section 10): the [belief] keys, the believed world built from
// the truth, and a comparison in which every solver plans on the belief and every run is
// scored in the truth.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <mutex>
#include <set>

#include "tdctm/env/belief.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/harness/solver.hpp"
#include "tdctm/plan/coverage.hpp"
#include "tdctm/plan/follower.hpp"
#include "tdctm/plan/sight.hpp"
#include "tdctm/scenario/load.hpp"
#include "test_util.hpp"

namespace tdctm {
namespace {

std::string error_of(const std::string& toml) {
  try {
    scenario::parse_scenario(toml, "s.toml");
  } catch (const scenario::ScenarioError& e) {
    return e.what();
  }
  return "";
}

// The keys, their checks and their hashes: the truth's hashes are those of a scenario with no
// [belief] at all; a belief changes the scenario's hash, not the world's.
TEST(Belief, KeysAreCheckedAndOnlyAnErrorChangesTheScenarioHash) {
  const auto base = scenario::parse_scenario("", "s");
  const auto truth = scenario::parse_scenario("[belief]\nmap = \"truth\"\nseed = 7\n", "s");
  EXPECT_EQ(scenario::scenario_hash(truth), scenario::scenario_hash(base));
  EXPECT_EQ(scenario::belief_hash(truth), "truth");
  EXPECT_EQ(scenario::belief_label(truth.belief), "truth");
  const auto drop = scenario::parse_scenario("[belief]\ndrop = 0.25\n", "s");
  EXPECT_EQ(drop.belief.effective_map(), scenario::BeliefMap::kPerturbed);  // a perturbation perturbs
  EXPECT_NE(scenario::scenario_hash(drop), scenario::scenario_hash(base));
  EXPECT_EQ(scenario::world_hash(drop), scenario::world_hash(base));  // the same truth
  EXPECT_NE(scenario::belief_hash(drop), "truth");
  EXPECT_EQ(scenario::belief_label(drop.belief), "perturbed (drop 0.25, seed 1)");
  auto other_seed = drop;
  other_seed.belief.seed = 2;
  EXPECT_NE(scenario::belief_hash(other_seed), scenario::belief_hash(drop));
  const auto none = scenario::parse_scenario("[belief]\nmap = \"none\"\ngt_sigma_m = 10\n", "s");
  EXPECT_EQ(scenario::belief_label(none.belief), "none (gt_sigma_m 10, seed 1)");
  // Bad values: one message naming the key, the value and what is allowed.
  EXPECT_NE(error_of("[belief]\ndrop = 1.5\n").find("belief.drop = 1.5: allowed: in [0, 1]"), std::string::npos);
  EXPECT_NE(error_of("[belief]\nmap = \"fog\"\n").find("belief.map = \"fog\": allowed: \"truth\", \"perturbed\", \"none\""),
            std::string::npos);
  EXPECT_NE(error_of("[belief]\ngt_sigma_m = -1\n").find("belief.gt_sigma_m = -1"), std::string::npos);
  EXPECT_NE(error_of("[belief]\nmap = \"none\"\nadd = 0.1\n").find("belief.add = 0.1: perturbs a map"),
            std::string::npos);
  EXPECT_NE(error_of("[belief]\nfoo = 1\n").find("unknown key \"belief.foo\"; allowed in [belief]: map, drop"),
            std::string::npos);
  // The keys are sweepable.
  auto p = base;
  scenario::set_by_name(p, "belief.drop", "0.1");
  scenario::set_by_name(p, "belief.map", "perturbed");
  EXPECT_EQ(p.belief.drop, 0.1);
  EXPECT_EQ(p.belief.map, scenario::BeliefMap::kPerturbed);
  EXPECT_THROW(scenario::set_by_name(p, "belief.map", "maybe"), scenario::ScenarioError);
}

scenario::Params paper(int k, const std::string& belief) {
  return scenario::parse_scenario("[gts]\ncount = " + std::to_string(k) + "\n[belief]\n" + belief, "s");
}

int count_covering(const std::vector<scenario::BuildingSpec>& b, double x, double y) {
  int n = 0;
  for (const auto& s : b) n += x >= s.x0 && x <= s.x1 && y >= s.y0 && y <= s.y1;
  return n;
}

// The believed world: the truth itself when told the truth; else the errors asked for, drawn
// reproducibly, with common random numbers across a sweep, GTs never inside a believed
// building, and the truth left as it was.
TEST(Belief, TheBelievedWorldHasTheErrorsAskedFor) {
  const env::World truth(paper(25, ""));
  const auto same = env::believed_params(truth.params, truth.city);
  EXPECT_EQ(scenario::world_hash(same), truth.world_hash);

  const env::World t1(paper(25, "drop = 0.1\n")), t2(paper(25, "drop = 0.25\n"));
  const auto b1 = env::believed_params(t1.params, t1.city), b2 = env::believed_params(t2.params, t2.city);
  const int n = static_cast<int>(t1.city.buildings().size());
  ASSERT_EQ(n, 144);
  EXPECT_NEAR(static_cast<double>(b1.city.buildings.size()), 0.9 * n, 0.06 * n);
  EXPECT_NEAR(static_cast<double>(b2.city.buildings.size()), 0.75 * n, 0.08 * n);
  // Nested: every building believed at drop = 0.25 is believed at 0.1 too.
  std::set<std::pair<double, double>> at1;
  for (const auto& s : b1.city.buildings) at1.insert({s.x0, s.y0});
  for (const auto& s : b2.city.buildings) EXPECT_TRUE(at1.count({s.x0, s.y0})) << s.x0 << ", " << s.y0;
  // The same draws again.
  EXPECT_EQ(scenario::world_hash(env::believed_params(t1.params, t1.city)), scenario::world_hash(b1));
  EXPECT_NE(scenario::world_hash(b1), t1.world_hash);
  // The GTs and the channel are the truth's; the generator's values stay (what map = none knows).
  for (int k = 0; k < 25; ++k) {
    EXPECT_EQ(b1.gts.given[k].x, t1.city.gt(k).x);
    EXPECT_EQ(b1.gts.given[k].y, t1.city.gt(k).y);
  }
  EXPECT_EQ(b1.channel.antennas, t1.params.channel.antennas);
  EXPECT_EQ(b1.city.built_fraction, t1.params.city.built_fraction);
  EXPECT_TRUE(b1.belief.is_truth());

  // Phantoms, heights, shifts: counts and sizes as asked, none covering a true GT.
  const env::World t3(paper(25, "add = 0.5\nheight_sigma = 0.3\nshift_sigma_m = 20\nseed = 3\n"));
  const auto b3 = env::believed_params(t3.params, t3.city);
  EXPECT_EQ(static_cast<int>(b3.city.buildings.size()), n + 72);
  double log_sum = 0, log_sq = 0, moved = 0;
  for (int i = 0; i < n; ++i) {
    const auto& tb = t3.city.buildings()[i];
    const auto& bb = b3.city.buildings[i];
    const double l = std::log(bb.h / tb.h);
    log_sum += l, log_sq += l * l;
    moved += std::hypot(bb.x0 - tb.x0, bb.y0 - tb.y0) > 0;
    EXPECT_NEAR(bb.x1 - bb.x0, tb.x1 - tb.x0, 1e-9);  // a shift keeps the footprint
  }
  EXPECT_NEAR(std::sqrt(log_sq / n - (log_sum / n) * (log_sum / n)), 0.3, 0.06);
  EXPECT_GT(moved, 0.9 * n);
  for (const auto& g : t3.city.gts()) EXPECT_EQ(count_covering(b3.city.buildings, g.x, g.y), 0);
  // The believed world builds (no believed GT on a believed building).
  EXPECT_NO_THROW(env::World{b3});

  // GT errors: about sigma per axis, inside the area, out of the believed buildings.
  const env::World t4(paper(40, "gt_sigma_m = 25\n"));
  const auto b4 = env::believed_params(t4.params, t4.city);
  EXPECT_EQ(b4.city.buildings.size(), t4.city.buildings().size());  // the true map
  double sq = 0;
  for (int k = 0; k < 40; ++k) {
    const auto& g = b4.gts.given[k];
    sq += (g.x - t4.city.gt(k).x) * (g.x - t4.city.gt(k).x) + (g.y - t4.city.gt(k).y) * (g.y - t4.city.gt(k).y);
    EXPECT_EQ(count_covering(b4.city.buildings, g.x, g.y), 0);
    EXPECT_TRUE(g.x >= 0 && g.x <= 1000 && g.y >= 0 && g.y <= 1000);
  }
  EXPECT_NEAR(std::sqrt(sq / 80), 25, 8);
  EXPECT_NO_THROW(env::World{b4});

  // No map: no building, the generator's values kept.
  const env::World t5(paper(10, "map = \"none\"\n"));
  const auto b5 = env::believed_params(t5.params, t5.city);
  EXPECT_TRUE(b5.city.buildings.empty());
  EXPECT_EQ(b5.city.height_scale_m, 50.0);
  const env::World w5(b5);
  EXPECT_EQ(w5.city.buildings().size(), 0u);
}

// A solver that records what it was given: the world it prepared and planned in, and the
// buildings and GT positions of the environment its policy saw at every decision.
struct Seen {
  std::mutex m;
  std::set<std::string> prepared, planned;
  std::set<size_t> buildings_seen;
  std::set<double> gt0_x_seen;
};
Seen& seen() {
  static Seen s;
  return s;
}
class Probe final : public harness::Solver {
 public:
  harness::Capabilities capabilities() const override { return {}; }
  harness::OptionSet& options() override { return set_; }
  harness::Summary prepare(const env::World& w, const harness::Budget&) override {
    std::lock_guard<std::mutex> l(seen().m);
    seen().prepared.insert(w.world_hash);
    return {};
  }
  harness::Episode episode(const env::World& w, const env::Realization&) const override {
    {
      std::lock_guard<std::mutex> l(seen().m);
      seen().planned.insert(w.world_hash);
    }
    harness::Episode ep;
    // Straight at the nearest unserved GT of the environment it is given.
    ep.policy = [](const env::Env& e) {
      {
        std::lock_guard<std::mutex> l(seen().m);
        seen().buildings_seen.insert(e.city().buildings().size());
        seen().gt0_x_seen.insert(e.city().gt(0).x);
      }
      int best = -1;
      for (int k = 0; k < e.gt_count(); ++k)
        if (!e.served(k) && (best < 0 || std::hypot(e.city().gt(k).x - e.position().x, e.city().gt(k).y - e.position().y) <
                                             std::hypot(e.city().gt(best).x - e.position().x, e.city().gt(best).y - e.position().y)))
          best = k;
      const Vec3 g = e.city().gt(best);
      return plan::step_toward(e, e.position(), {g.x, g.y, e.position().z});
    };
    return ep;
  }

 private:
  harness::OptionSet set_{"probe"};
};

// The rule the architecture keeps: a solver prepares and plans in the believed world only, its
// policy reads the believed map and GT positions only, and the runs are scored in the truth.
// A building planted in the truth that the belief lacks (map = none: the belief lacks every
// building) changes no solver's plan, and changes the score.
TEST(Belief, SolversSeeOnlyTheBeliefAndRunsAreScoredInTheTruth) {
  harness::registry().add("belief-probe", "test", [] { return std::make_unique<Probe>(); });
  // The truth: a wall across the area, 300 m tall, between the start region and the GTs.
  const auto gts = test::write_file("belief_gts.csv", "x,y\n100,900\n900,900\n500,850\n");
  const auto wall = test::write_file("belief_wall.csv", "x0,y0,x1,y1,height\n0,600,1000,620,300\n");
  const auto open = test::write_file("belief_open.csv", "x0,y0,x1,y1,height\n0,10,5,15,5\n");
  auto scen = [&](const std::string& city, const std::string& belief) {
    return scenario::parse_scenario("[city]\nfile = \"" + city + "\"\n[gts]\nfile = \"" + gts +
                                        "\"\n[channel]\nfading = \"los_only\"\n[mission]\nrealizations = 3\n" +
                                        belief,
                                    "s");
  };
  auto run = [&](const scenario::Params& p) {
    harness::CompareConfig cfg;
    cfg.scenarios = {p};
    cfg.scenario_labels = {"s"};
    cfg.solvers = {{"belief-probe", {}}};
    cfg.realizations = 3;
    cfg.jobs = 1;
    cfg.progress = false;
    return harness::run_compare(cfg);
  };
  const auto walled = scen(wall, "[belief]\nmap = \"none\"\ngt_sigma_m = 30\n");
  const auto clear = scen(open, "[belief]\nmap = \"none\"\ngt_sigma_m = 30\n");
  // The two truths differ; what the solvers are told does not (no map, the same GT errors).
  const env::World tw(walled), tc(clear);
  const auto bw = env::believed_params(walled, tw.city), bc = env::believed_params(clear, tc.city);
  ASSERT_NE(tw.world_hash, tc.world_hash);
  ASSERT_EQ(scenario::world_hash(bw), scenario::world_hash(bc));
  const std::string told = scenario::world_hash(bw);

  seen().prepared.clear(), seen().planned.clear(), seen().buildings_seen.clear(), seen().gt0_x_seen.clear();
  const auto a = run(walled);
  const auto b = run(clear);
  // Prepared and planned in the belief only; every decision saw no building and the believed
  // (not the true) position of GT 0.
  EXPECT_EQ(seen().prepared, std::set<std::string>{told});
  EXPECT_EQ(seen().planned, std::set<std::string>{told});
  EXPECT_EQ(seen().buildings_seen, std::set<size_t>{0});
  EXPECT_EQ(seen().gt0_x_seen, std::set<double>{bw.gts.given[0].x});
  EXPECT_NE(bw.gts.given[0].x, 100.0);
  // The outputs say so.
  ASSERT_EQ(a.belief_labels.size(), 1u);
  EXPECT_EQ(a.belief_labels[0], "none (gt_sigma_m 30, seed 1)");
  EXPECT_EQ(a.belief_world_hashes[0], told);
  EXPECT_EQ(a.belief_hashes[0], scenario::belief_hash(walled));
  // Scored in the truth: the wall the probe never saw changes the runs.
  ASSERT_EQ(a.runs.size(), 3u);
  ASSERT_EQ(b.runs.size(), 3u);
  bool differs = false;
  for (int r = 0; r < 3; ++r)
    differs = differs || a.runs[r].metrics.mission_time_s != b.runs[r].metrics.mission_time_s ||
              a.runs[r].metrics.served != b.runs[r].metrics.served ||
              a.runs[r].metrics.violations != b.runs[r].metrics.violations;
  EXPECT_TRUE(differs);
}

// Told the truth (the default), a comparison is the one it was before beliefs existed: the
// believed world is the truth's own object, and a few runs are pinned bit for bit.
TEST(Belief, TheTruthChangesNoRun) {
  harness::CompareConfig cfg;
  cfg.scenarios = {scenario::parse_scenario("[gts]\ncount = 10\n", "s")};
  cfg.scenario_labels = {"K=10"};
  cfg.solvers = {{"greedy", {}}, {"aco", {}}};
  cfg.realizations = 2;
  cfg.jobs = 1;
  cfg.progress = false;
  const auto r = harness::run_compare(cfg);
  ASSERT_EQ(r.runs.size(), 4u);
  EXPECT_EQ(r.belief_hashes[0], "truth");
  EXPECT_EQ(r.belief_world_hashes[0], r.world_hashes[0]);
  // Pinned from the code before [belief] existed (`tdctm compare --solvers greedy,aco --K 10
  // --realizations 2` at 16d38e6; runs.csv's mission_time_s).
  const double want[4] = {161.48138910858222, 124.39926749681644, 123.65854540793659, 129.73750299892271};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(r.runs[i].metrics.mission_time_s, want[i]) << i;
}

// A planner's sight rule: with no map, the links of line-of-sight probability >= p_min; a GT
// searched for, only at its search point; with a slack, sight from four ground points around
// the GT too.
TEST(Belief, BelievedSightFollowsItsRules) {
  scenario::CityParams cp;
  const city::LosProbability prob(cp);
  plan::BelievedSight s({{500, 500}, {100, 100}}, prob, 0.8);
  const double r = prob.radius_m(0.8, 100);
  EXPECT_TRUE(s.sees(0, {500 + r - 1, 500, 100}));
  EXPECT_FALSE(s.sees(0, {500 + r + 1, 500, 100}));
  s.set_search(0, Vec3{500, 500, 125});
  EXPECT_TRUE(s.searched(0));
  EXPECT_TRUE(s.sees(0, {500, 500.5, 125}));
  EXPECT_FALSE(s.sees(0, {500 + r / 2, 500, 100}));  // in range, but not the search point
  EXPECT_TRUE(s.sees(1, {100, 100 + r / 2, 100}));   // GT 1 is not searched for
  s.set_search(0, std::nullopt);
  EXPECT_TRUE(s.sees(0, {500 + r / 2, 500, 100}));
  // The slack: a low wall just west of the GT hides a UAV in the east from the ground point
  // 25 m west of the GT (the ray starts behind the wall), not from the GT itself.
  const city::City map(1000.0, {{480, 400, 490, 600, 5}}, {{500, 500}});
  const Vec3 east{620, 500, 80};
  ASSERT_TRUE(map.los(map.gt(0), east));
  plan::BelievedSight tight({{500, 500}}, std::nullopt, 0, map, 0), slack({{500, 500}}, std::nullopt, 0, map, 25);
  EXPECT_TRUE(tight.sees(0, east));
  EXPECT_FALSE(slack.sees(0, east));
  EXPECT_TRUE(slack.sees(0, {380, 500, 80}));  // west: over the wall from every ground point
  // Through the city: City::sees applies the rule, City::los does not.
  const city::City ruled = map.with_sight(std::make_shared<plan::BelievedSight>(slack));
  EXPECT_TRUE(ruled.los(ruled.gt(0), east));
  EXPECT_FALSE(ruled.sees(0, east));
}

// A GT position known to within a slack: a service position must wake the GT from that much
// farther away on the ground, so the region shrinks by about the slack.
TEST(Belief, CoverageWithSlackServesFromFartherOnly) {
  auto p = scenario::parse_scenario("[gts]\ncount = 3\n[city]\nbuilt_fraction = 0.01\n", "s");
  const env::World w(p);
  plan::CoverageOptions o;
  o.cell_m = 10;
  const plan::Coverage exact(w, o);
  o.gt_slack_m = 30;
  const plan::Coverage slack(w, o);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(slack.region_nodes(k), exact.region_nodes(k)) << k;
    EXPECT_GT(slack.region_nodes(k), 0) << k;
  }
  // On the ground ray from GT 0 at z_min: served out to the range less the slack.
  const Vec3 g = w.city.gt(0);
  const double z = w.params.uav.z_min_m, R = exact.wake_range_m();
  const double reach = std::sqrt(R * R - z * z);
  const double dir = g.x < 500 ? 1 : -1;
  auto at = [&](double r) { return Vec3{g.x + dir * r, g.y, z}; };
  if (w.city.los(g, at(reach - 1)) && w.city.los(g, at(reach - 31))) {
    EXPECT_TRUE(exact.serves(0, at(reach - 1)));
    EXPECT_FALSE(slack.serves(0, at(reach - 1)));
    EXPECT_TRUE(slack.serves(0, at(reach - 31)));
  }
}

harness::CompareResult compare_under(const std::string& belief, const std::vector<std::string>& solvers,
                                     int k, int realizations) {
  harness::CompareConfig cfg;
  cfg.scenarios = {scenario::parse_scenario("[gts]\ncount = " + std::to_string(k) + "\n" + belief, "s")};
  cfg.scenario_labels = {"s"};
  for (const auto& s : solvers) cfg.solvers.push_back({s, {}});
  cfg.realizations = realizations;
  cfg.jobs = 1;
  cfg.progress = false;
  return harness::run_compare(cfg);
}

// Told no map, ompl plans with the line-of-sight probability and searches for the GTs its
// model got wrong: every mission completes (planning on an empty map as if every GT were in
// sight completed 1 of 25 at K = 25).
TEST(Belief, OmplWithNoMapPlansWithTheLosProbabilityAndCompletes) {
  const auto r = compare_under("[belief]\nmap = \"none\"\n", {"ompl"}, 10, 4);
  ASSERT_EQ(r.runs.size(), 4u);
  for (const auto& run : r.runs) EXPECT_TRUE(run.success()) << run.realization << ": " << run.error;
  const auto& decided = r.solvers[0][0].summary.decided_by;
  EXPECT_NE(decided.find("line-of-sight probability >= 0.8 with no map"), std::string::npos)
      << decided;
}

// Told a map with half its buildings missing, ompl plans links the truth blocks; it comes back
// for each GT that slept where its model said it would wake (it completed 17 of 25 at K = 25
// before it searched).
TEST(Belief, OmplComesBackForTheGtsItsMapGotWrong) {
  const auto r = compare_under("[belief]\ndrop = 0.5\n", {"ompl"}, 25, 3);
  ASSERT_EQ(r.runs.size(), 3u);
  for (const auto& run : r.runs) EXPECT_TRUE(run.success()) << run.realization << ": " << run.error;
}

// replan_effort=adaptive (the default) replans in full while the model is the truth's, so a
// truth run is the run of replan_effort=full step for step; told GT positions 50 m off, its
// lighter replans fly other routes, and every mission still completes.
TEST(Belief, OmplReplansInFullInTheTruthAndLighterUnderAWrongModel) {
  auto runs = [](const std::string& belief, const std::string& effort) {
    harness::CompareConfig cfg;
    cfg.scenarios = {scenario::parse_scenario("[gts]\ncount = 10\n" + belief, "s")};
    cfg.scenario_labels = {"s"};
    cfg.solvers.push_back({"ompl", {{"replan_effort", effort}}});
    cfg.realizations = 3;
    cfg.jobs = 1;
    cfg.progress = false;
    return harness::run_compare(cfg).runs;
  };
  const auto truth = runs("", "adaptive"), truth_full = runs("", "full");
  ASSERT_EQ(truth.size(), 3u);
  for (size_t i = 0; i < truth.size(); ++i) {
    EXPECT_EQ(truth[i].metrics.mission_time_s, truth_full[i].metrics.mission_time_s) << i;
    EXPECT_EQ(truth[i].trajectory.size(), truth_full[i].trajectory.size()) << i;
  }
  const auto told = runs("[belief]\ngt_sigma_m = 50\n", "adaptive"),
             told_full = runs("[belief]\ngt_sigma_m = 50\n", "full");
  bool differs = false;
  for (size_t i = 0; i < told.size(); ++i) {
    EXPECT_TRUE(told[i].success()) << i << ": " << told[i].error;
    EXPECT_TRUE(told_full[i].success()) << i << ": " << told_full[i].error;
    differs = differs || told[i].trajectory.size() != told_full[i].trajectory.size() ||
              told[i].metrics.mission_time_s != told_full[i].metrics.mission_time_s;
  }
  EXPECT_TRUE(differs) << "the effort should change the replans under a wrong model";
  // A value outside the choices is refused, naming the key and the choices.
  auto ompl = harness::registry().create({"ompl", {}});
  try {
    ompl->options().set("replan_effort", "some");
    ADD_FAILURE() << "replan_effort = some was accepted";
  } catch (const std::exception& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("replan_effort"), std::string::npos) << m;
    EXPECT_NE(m.find("adaptive"), std::string::npos) << m;
  }
}

// Told GT positions 50 m off, the yardsticks search around a GT that stays asleep overhead
// (greedy completed 3 of 25 at K = 25 before the follower searched).
TEST(Belief, YardsticksFindGtsTheyWereToldWrong) {
  const auto r = compare_under("[belief]\ngt_sigma_m = 50\n", {"greedy", "aco"}, 25, 3);
  ASSERT_EQ(r.runs.size(), 6u);
  for (const auto& run : r.runs)
    EXPECT_TRUE(run.success()) << run.solver << " " << run.realization << ": " << run.error;
}

}  // namespace
}  // namespace tdctm
