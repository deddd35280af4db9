#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <regex>
#include <sstream>

#include "tdctm/harness/compare.hpp"
#include "tdctm/harness/stats.hpp"
#include "tdctm/plan/follower.hpp"
#include "tdctm/scenario/load.hpp"
#include "test_util.hpp"

using namespace tdctm;
using namespace tdctm::harness;

TEST(Stats, WilsonKnownValues) {
  const auto w = wilson(8, 10);
  EXPECT_NEAR(w.lo, 0.49016247153664183, 1e-12);
  EXPECT_NEAR(w.hi, 0.9433178485456247, 1e-12);
  const auto all = wilson(25, 25);
  EXPECT_NEAR(all.hi, 1.0, 1e-12);
  EXPECT_NEAR(all.lo, 25.0 / (25 + 1.959963984540054 * 1.959963984540054), 1e-12);
  EXPECT_EQ(wilson(0, 0).lo, 0.0);
  EXPECT_EQ(wilson(0, 0).hi, 1.0);
}

// The statistics over seeds and realizations, against cases computed by hand.
TEST(Stats, InterquartileMeanBootstrapAndProbabilityOfImprovement) {
  EXPECT_DOUBLE_EQ(iqm({1, 2, 3, 4, 5, 6, 7, 8}), 4.5);  // 3, 4, 5, 6
  EXPECT_DOUBLE_EQ(iqm({10, 1, 2, 3}), 2.5);             // 2, 3
  EXPECT_DOUBLE_EQ(iqm({1, 2, 3, 4, 100}), 3.0);         // floor(5 / 4) = 1 cut per end
  EXPECT_DOUBLE_EQ(iqm({5}), 5.0);
  EXPECT_TRUE(std::isnan(iqm({})));
  // (1 < 2) + (1 < 3) + (2 = 2) / 2 + (2 < 3) over 4 pairs.
  EXPECT_DOUBLE_EQ(probability_of_improvement({1, 2}, {2, 3}), 0.875);
  EXPECT_DOUBLE_EQ(probability_of_improvement({2, 3}, {1, 2}), 0.125);
  EXPECT_TRUE(std::isnan(probability_of_improvement({}, {1})));
  auto mean = [](std::vector<double> x) {
    double s = 0;
    for (double v : x) s += v;
    return s / static_cast<double>(x.size());
  };
  // Resampled within strata: constant strata give the pooled mean in every resample...
  const auto fixed = stratified_bootstrap({{1, 1, 1}, {5, 5, 5}}, +mean, 500);
  EXPECT_DOUBLE_EQ(fixed.lo, 3.0);
  EXPECT_DOUBLE_EQ(fixed.hi, 3.0);
  // ... where one stratum of the same six values would not.
  const auto pooled = stratified_bootstrap({{1, 1, 1, 5, 5, 5}}, +mean, 500);
  EXPECT_LT(pooled.lo, 3.0);
  EXPECT_GT(pooled.hi, 3.0);
  // Two draws from {0, 1}: the mean is 0 (p = 1/4), 0.5 (1/2) or 1 (1/4); the 2.5 % and 97.5 %
  // quantiles of 2 000 resamples are 0 and 1.
  const auto coin = stratified_bootstrap({{0, 1}}, +mean, 2000, 0.95, 7);
  EXPECT_DOUBLE_EQ(coin.lo, 0.0);
  EXPECT_DOUBLE_EQ(coin.hi, 1.0);
  // Reproducible from its seed; IQM as the statistic; bad arguments refused.
  const std::vector<std::vector<double>> runs = {{150, 160, 170, 400}, {140, 150, 155, 158}};
  const auto a = stratified_bootstrap(runs, iqm, 300, 0.95, 3), b = stratified_bootstrap(runs, iqm, 300, 0.95, 3);
  EXPECT_EQ(a.lo, b.lo);
  EXPECT_EQ(a.hi, b.hi);
  EXPECT_LE(a.lo, iqm({150, 160, 170, 400, 140, 150, 155, 158}));
  EXPECT_GE(a.hi, iqm({150, 160, 170, 400, 140, 150, 155, 158}));
  EXPECT_THROW(stratified_bootstrap(runs, iqm, 0), std::invalid_argument);
  EXPECT_THROW(stratified_bootstrap(runs, iqm, 10, 1.0), std::invalid_argument);
  EXPECT_TRUE(std::isnan(stratified_bootstrap({{}}, iqm).lo));
}

// The table over training seeds, against a case computed by hand: a learner over two seeds
// (4 realizations each, one failure) beside aco.
TEST(Seeds, TableOverSeedsMatchesAHandComputedCase) {
  CompareConfig cfg;
  cfg.scenarios = {scenario::Params{}};
  cfg.scenario_labels = {"K=25"};
  CompareResult r;
  r.solvers.resize(1);
  auto add = [&](const std::string& name, long seed) {
    SolverRecord rec;
    rec.spec.name = name;
    if (seed >= 0) rec.spec.options = {{"episodes", "9"}, {"seed", std::to_string(seed)}};
    rec.caps.needs_training = seed >= 0;
    rec.options = {{"seed", seed >= 0 ? seed : 1}};  // aco's seed is no training seed
    r.solvers[0].push_back(rec);
  };
  add("sac", 1);
  add("sac", 2);
  add("aco", -1);
  const std::vector<std::vector<double>> t = {{100, 110, 120, -1}, {90, 100, 130, 140}, {105, 115, 125, 135}};
  for (int so = 0; so < 3; ++so)
    for (int i = 0; i < 4; ++i) {
      RunRecord x;
      x.solver = so;
      x.realization = i;
      x.metrics.success = t[so][i] > 0;
      x.metrics.mission_time_s = t[so][i] > 0 ? t[so][i] : 999;
      r.runs.push_back(x);
    }
  const auto rows = seed_table(cfg, r);
  ASSERT_EQ(rows.size(), 2u);
  const auto& l = rows[0];
  EXPECT_EQ(l.solver, "sac:episodes=9");
  EXPECT_EQ(l.seeds, (std::vector<long>{1, 2}));
  EXPECT_EQ(l.runs, 8);
  EXPECT_EQ(l.successes, 7);
  EXPECT_EQ(l.seed_successes, (std::vector<int>{3, 4}));
  EXPECT_DOUBLE_EQ(l.seed_means[0], 110.0);
  EXPECT_DOUBLE_EQ(l.seed_means[1], 115.0);
  // Sorted: 90 100 100 110 120 130 140 inf; two cut from each end: (100 + 110 + 120 + 130) / 4.
  EXPECT_DOUBLE_EQ(l.iqm, 115.0);
  EXPECT_LE(l.iqm_lo, 115.0);
  EXPECT_GE(l.iqm_hi, 115.0);
  // Per realization against aco's 105 115 125 135: (100, 90) vs 105: 1; (110, 100) vs 115: 1;
  // (120, 130) vs 125: 1/2; (failed, 140) vs 135: 0; the mean 2.5 / 4.
  EXPECT_DOUBLE_EQ(l.poi_aco, 0.625);
  EXPECT_TRUE(std::isnan(l.poi_ompl));
  const auto& a = rows[1];
  EXPECT_EQ(a.seeds, (std::vector<long>{-1}));
  EXPECT_DOUBLE_EQ(a.iqm, 120.0);
  EXPECT_DOUBLE_EQ(a.poi_aco, 0.5);
  // seeds.csv: the seeds listed, aco's empty.
  const auto csv = seeds_csv(cfg, r);
  EXPECT_NE(csv.find("K=25,25,sac:episodes=9,1 2,2,8,7,0.875"), std::string::npos) << csv;
  EXPECT_NE(csv.find("K=25,25,aco,,1,4,4,1"), std::string::npos) << csv;
}

// The two-level bootstrap resamples the seeds too: runs that differ only between seeds (every
// realization alike) still get an interval, which resampling the realizations alone would not
// give; runs that differ only between realizations get one from the realizations.
TEST(Stats, TwoLevelBootstrapResamplesRealizationsAndSeeds) {
  auto mean = [](std::vector<double> x) {
    double s = 0;
    for (double v : x) s += v;
    return s / static_cast<double>(x.size());
  };
  const auto same = two_level_bootstrap({{1, 1}, {1, 1}, {1, 1}}, +mean, 500);
  EXPECT_DOUBLE_EQ(same.lo, 1.0);
  EXPECT_DOUBLE_EQ(same.hi, 1.0);
  const auto seeds = two_level_bootstrap({{1, 3}, {1, 3}, {1, 3}}, +mean, 2000);
  EXPECT_LT(seeds.lo, 1.9);
  EXPECT_GT(seeds.hi, 2.1);
  EXPECT_DOUBLE_EQ(stratified_bootstrap({{1, 1, 1}, {3, 3, 3}}, +mean, 500).lo, 2.0);  // by seed: none
  const auto reals = two_level_bootstrap({{1}, {3}, {1}, {3}}, +mean, 2000);
  EXPECT_LT(reals.lo, 1.6);
  EXPECT_GT(reals.hi, 2.4);
  const auto again = two_level_bootstrap({{1, 3}, {1, 3}, {1, 3}}, +mean, 2000);
  EXPECT_EQ(seeds.lo, again.lo);
  EXPECT_THROW(two_level_bootstrap({{1}}, +mean, 0), std::invalid_argument);
  EXPECT_TRUE(std::isnan(two_level_bootstrap({{}, {}}, +mean).lo));
  // Paired probability of improvement: per task, then the mean over tasks.
  EXPECT_DOUBLE_EQ(probability_of_improvement_by_task({{1, 3}, {5}}, {{2}, {4}}),
                   0.25);  // task 0: 1/2, task 1: 0
}

TEST(Seeds, ExpandGivesEachLearnerOneRowPerSeed) {
  const auto specs = parse_solver_list("aco,sac:episodes=5:seed=9,ddpg");
  const auto out = expand_seeds(specs, {1, 2});
  ASSERT_EQ(out.size(), 5u);
  EXPECT_EQ(out[0].label(), "aco");
  EXPECT_EQ(out[1].label(), "sac:episodes=5:seed=1");
  EXPECT_EQ(out[2].label(), "sac:episodes=5:seed=2");
  EXPECT_EQ(out[4].label(), "ddpg:seed=2");
  EXPECT_EQ(label_without_seed(out[2]), "sac:episodes=5");
  EXPECT_EQ(expand_seeds(specs, {}).size(), 3u);
  // A given actor file is one training: refused.
  EXPECT_THROW(expand_seeds(parse_solver_list("sac:checkpoint=a.actor"), {1, 2}), OptionError);
}

TEST(Stats, StudentTIntervalKnownValues) {
  EXPECT_NEAR(student_t_quantile(0.975, 4), 2.7764451051977987, 1e-12);
  EXPECT_NEAR(student_t_quantile(0.975, 24), 2.0638985616280205, 1e-12);
  const auto m = mean_ci({1, 2, 3, 4, 5});
  EXPECT_DOUBLE_EQ(m.mean, 3.0);
  EXPECT_NEAR(m.ci.lo, 1.0367568385224393, 1e-12);
  EXPECT_NEAR(m.ci.hi, 4.9632431614775605, 1e-12);
  EXPECT_TRUE(std::isnan(mean_ci({}).mean));
  EXPECT_EQ(mean_ci({7}).ci.lo, 7.0);
  EXPECT_DOUBLE_EQ(quantile({1, 2, 3, 4}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(quantile({1, 2, 3, 4}, 0.25), 1.75);
}

TEST(Options, ByNameWithClearErrors) {
  auto s = registry().create({"aco", {{"ants", "64"}, {"iterations", "5"}}});
  EXPECT_EQ(s->options().to_json()["ants"], 64);
  EXPECT_EQ(s->options().to_json()["iterations"], 5);
  try {
    registry().create({"aco", {{"ants", "0"}}});
    FAIL();
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("option ants = \"0\": allowed: [1,"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(registry().create({"aco", {{"antz", "3"}}}), OptionError);
  EXPECT_THROW(registry().create({"aco", {{"beta", "nan"}}}), OptionError);
  EXPECT_THROW(registry().create({"nosuch", {}}), OptionError);
  const auto specs = parse_solver_list("aco:ants=64:iterations=500,scan:altitude=100,ompl+ipopt");
  ASSERT_EQ(specs.size(), 3u);
  EXPECT_EQ(specs[0].options.size(), 2u);
  EXPECT_EQ(specs[1].options[0].second, "100");
  EXPECT_EQ(specs[2].name, "ompl+ipopt");
  EXPECT_EQ(specs[0].label(), "aco:ants=64:iterations=500");
  EXPECT_THROW(parse_solver_list("aco:ants"), OptionError);
  EXPECT_THROW(parse_solver_list("aco,,scan"), OptionError);
}

TEST(Budget, CapsAndTime) {
  Budget b(Budget::kNoTimeLimit, 10);
  EXPECT_FALSE(b.should_stop(9));
  EXPECT_TRUE(b.should_stop(10));
  Budget t(0.0);
  EXPECT_TRUE(t.should_stop());
  bool flag = false;
  Budget c;
  c.also([&] { return flag; });
  EXPECT_FALSE(c.should_stop());
  flag = true;
  EXPECT_TRUE(c.should_stop());
}

namespace {
// A solver that throws in realization 2 and flies straight to GT 0 otherwise.
class Thrower final : public Solver {
 public:
  Thrower() : set_("thrower") {}
  Capabilities capabilities() const override { return {}; }
  OptionSet& options() override { return set_; }
  Summary prepare(const env::World&, const Budget&) override { return {}; }
  Episode episode(const env::World& w, const env::Realization& r) const override {
    if (r.index == 2) throw std::runtime_error("boom in realization 2\n  from a second line");
    Episode e;
    e.policy = plan::follow_route({});
    return e;
  }

 private:
  OptionSet set_;
};

CompareConfig small_config(int jobs, const std::string& out) {
  CompareConfig cfg;
  auto p = scenario::load_scenario("");
  p.gts.count = 8;
  cfg.scenarios = {p};
  cfg.scenario_labels = {"K=8"};
  p.gts.count = 5;
  cfg.scenarios.push_back(p);
  cfg.scenario_labels.push_back("K=5");
  cfg.solvers = parse_solver_list("scan,aco:iterations=30,thrower");
  cfg.realizations = 6;
  cfg.jobs = jobs;
  cfg.out_dir = out;
  cfg.progress = false;
  return cfg;
}

std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  return test::read_csv_rows(path);
}

// runs.csv without its wall-clock columns (prepare_s, plan_s, act_s, decision_us) and rank.
std::vector<std::vector<std::string>> deterministic_part(std::vector<std::vector<std::string>> r) {
  for (auto& row : r) row.erase(row.begin() + 22, row.begin() + 27);
  return r;
}
}  // namespace

class HarnessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!registry().has("thrower"))
      registry().add("thrower", "test", [] { return std::make_unique<Thrower>(); });
  }
};

TEST_F(HarnessTest, SameResultsWhateverTheJobsAndFailuresRecorded) {
  const auto dir = test::temp_dir();
  const auto c1 = small_config(1, dir + "/j1"), c2 = small_config(2, dir + "/j2");
  const auto r1 = run_compare(c1);
  write_outputs(c1, r1);
  const auto r2 = run_compare(c2);
  write_outputs(c2, r2);
  const auto a = read_csv(dir + "/j1/runs.csv"), b = read_csv(dir + "/j2/runs.csv");
  // Header + scenarios x solvers x realizations rows.
  ASSERT_EQ(a.size(), 1u + 2 * 3 * 6);
  EXPECT_EQ(a[0].size(), 30u);
  EXPECT_EQ(a[0][26], "rank");
  EXPECT_EQ(a[0][28], "belief_hash");
  EXPECT_EQ(a[0].back(), "train_seed");
  EXPECT_EQ(a[1][27], "truth");  // what the solvers were told
  EXPECT_EQ(a[1].back(), "");    // no solver here trains
  EXPECT_EQ(a[0][0], "scenario");
  EXPECT_EQ(a[0][12], "mission_time_s");
  EXPECT_EQ(deterministic_part(a), deterministic_part(b));
  // The throwing solver: realization 2 failed with its message, the others ran.
  int failed = 0, ok = 0;
  for (const auto& row : a) {
    if (row[3] != "thrower") continue;
    if (row[4] == "2") {
      EXPECT_EQ(row[9], "failed");
      // A multi-line error is one line in runs.csv.
      EXPECT_EQ(row[10], "boom in realization 2 |   from a second line");
      EXPECT_EQ(row[11], "0");
      ++failed;
    } else {
      EXPECT_EQ(row[9], "ok");
      ++ok;
    }
  }
  EXPECT_EQ(failed, 2);
  EXPECT_EQ(ok, 10);
  // The summary counts the failure: 5 of 6 for the thrower.
  const auto s = read_csv(dir + "/j1/summary.csv");
  ASSERT_EQ(s.size(), 1u + 2 * 3);
  for (const auto& row : s)
    if (row[3] == "thrower") EXPECT_EQ(row[6], "5");
  // summary.md says why the thrower's run failed: its first failure, on one line.
  const auto md = test::slurp(dir + "/j1/summary.md");
  EXPECT_NE(md.find("| thrower | K=8 | 1 of 6 | realization 2: boom in realization 2   from a second line |"),
            std::string::npos)
      << md;
  // Every file is there.
  for (const char* f : {"runs.csv", "summary.csv", "summary.md", "results.sqlite", "meta.json",
                        "trajectories/K_8__scan.csv"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/j1/" + f)) << f;
  const auto meta = nlohmann::json::parse(test::slurp(dir + "/j1/meta.json"));
  EXPECT_EQ(meta["scenarios"].size(), 2u);
  EXPECT_EQ(meta["scenarios"][0]["solvers"][1]["options"]["iterations"], 30);
  EXPECT_FALSE(meta["git_commit"].get<std::string>().empty());
  // Every library version is named (Debian's OMPL leaves OMPL_VERSION empty).
  EXPECT_TRUE(std::regex_match(meta["libraries"]["ompl"].get<std::string>(), std::regex(R"(\d+\.\d+\.\d+)")))
      << meta["libraries"];

  // results.sqlite holds the same runs as runs.csv.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2((dir + "/j1/results.sqlite").c_str(), &db, SQLITE_OPEN_READONLY,
                            nullptr),
            SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db,
                               "SELECT sc.label, so.label, r.realization, r.success, "
                               "r.mission_time_s, r.steps FROM runs r JOIN scenarios sc ON "
                               "sc.id = r.scenario_id JOIN solvers so ON so.id = r.solver_id "
                               "ORDER BY r.rowid",
                               -1, &st, nullptr),
            SQLITE_OK);
  size_t i = 1;
  while (sqlite3_step(st) == SQLITE_ROW) {
    ASSERT_LT(i, a.size());
    EXPECT_EQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), a[i][0]);
    EXPECT_EQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 1)), a[i][3]);
    EXPECT_EQ(std::to_string(sqlite3_column_int(st, 2)), a[i][4]);
    EXPECT_EQ(std::to_string(sqlite3_column_int(st, 3)), a[i][11]);
    EXPECT_EQ(std::to_string(sqlite3_column_int(st, 5)), a[i][13]);
    if (!a[i][12].empty()) EXPECT_DOUBLE_EQ(sqlite3_column_double(st, 4), std::stod(a[i][12]));
    ++i;
  }
  EXPECT_EQ(i, a.size());
  sqlite3_finalize(st);
  sqlite3_close(db);
}

TEST(CompareCli, RefusesBadSolversAndWritesTables) {
  auto r = test::run_tdctm("compare --solvers scan,nosuch --quiet --out /tmp/x");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown solver \"nosuch\""), std::string::npos) << r.err;
  r = test::run_tdctm("compare --solvers aco:ants=0 --quiet");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("option ants = \"0\""), std::string::npos) << r.err;
  r = test::run_tdctm("compare --solvers scan --out /proc/nope --quiet");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("cannot create or write"), std::string::npos) << r.err;
  const auto dir = test::temp_dir();
  r = test::run_tdctm("compare --solvers scan,aco --K 5,7 --realizations 3 --out " + dir +
                      " --quiet --sweep N_t=4,8");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("K=7,N_t=8"), std::string::npos) << r.out;
  EXPECT_EQ(read_csv(dir + "/runs.csv").size(), 1u + 4 * 2 * 3);
}
