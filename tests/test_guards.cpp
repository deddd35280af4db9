// NaN and infinity injected at each numerical guard of docs/model.md section 5 and 6: the action boundary,
// zero forcing with singular channels, the reward of extreme pheromone, a policy that returns
// NaN inside a comparison, a diverged DDPG actor, and statistics of empty sets.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>
#include <regex>

#include "ddpg/trainer.hpp"
#include "tdctm/channel/channel.hpp"
#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/harness/stats.hpp"
#include "tdctm/scenario/load.hpp"
#include "test_util.hpp"

using namespace tdctm;
using channel::cd;

namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;

scenario::Params los_only(int k, int antennas = 4) {
  auto p = scenario::load_scenario("");
  p.channel.fading = scenario::Fading::kLosOnly;
  p.channel.antennas = antennas;
  p.gts.count = k;
  return p;
}

// Any "nan" or "inf" printed as a number (not inside words such as "infeasible").
bool prints_non_finite(const std::string& text) {
  static const std::regex re("(^|[^A-Za-z0-9_])-?(nan|inf|infinity)([^A-Za-z0-9_]|$)",
                             std::regex::icase);
  return std::regex_search(text, re);
}

}  // namespace

// (a) The environment refuses a non-finite action at its boundary and changes nothing.
TEST(Guards, EnvRefusesEveryNonFiniteActionComponentAndChangesNothing) {
  const env::World w(los_only(3), city::City(1000.0, {}, {{100, 100}, {900, 900}, {100, 900}}));
  env::Env e(w.params, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  e.step({10, kPi / 2, 0});
  const auto q = e.position();
  const double zeta = e.zeta();
  for (double bad : {kNan, kInf, -kInf})
    for (int c = 0; c < 3; ++c) {
      env::Action a{10, kPi / 2, 0};
      (c == 0 ? a.v : c == 1 ? a.phi : a.theta) = bad;
      try {
        e.step(a);
        ADD_FAILURE() << "accepted component " << c << " = " << bad;
      } catch (const std::invalid_argument& ex) {
        EXPECT_NE(std::string(ex.what()).find("every component must be a finite number"),
                  std::string::npos)
            << ex.what();
      }
      EXPECT_EQ(e.step_index(), 1);
      EXPECT_EQ(e.position().x, q.x);
      EXPECT_EQ(e.zeta(), zeta);
      EXPECT_EQ(e.metrics().steps, 1);
    }
  EXPECT_EQ(e.step({10, kPi / 2, 0}).n, 2);  // still usable
}

// (b) Zero forcing: a group whose H H^H is singular (identical rows, a zero row, a NaN row)
// has rho2 = 0, i.e. an infinite hover time, and is never chosen.
TEST(Guards, ZeroForcingOfSingularChannelsHasZeroSnr) {
  const int nt = 4;
  std::vector<cd> gram(nt * nt), linv(nt * nt);
  auto snr = [&](std::vector<cd> h) {
    return channel::zf_group_snr(h.data(), static_cast<int>(h.size()) / nt, nt, gram.data(),
                                 linv.data());
  };
  const std::vector<cd> a = {{1, 0.2}, {-0.3, 0.8}, {0.5, -0.5}, {0.1, 0.9}};
  const std::vector<cd> b = {{0.2, 1}, {0.7, -0.1}, {-0.4, 0.3}, {0.9, 0.2}};
  auto rows = [](std::initializer_list<std::vector<cd>> rs) {
    std::vector<cd> out;
    for (const auto& r : rs) out.insert(out.end(), r.begin(), r.end());
    return out;
  };
  const std::vector<cd> zero(nt, 0.0), nan_row(nt, cd(kNan, 0)), inf_row(nt, cd(kInf, 0));
  EXPECT_GT(snr(rows({a, b})), 0.0);
  EXPECT_EQ(snr(rows({a, a})), 0.0);        // identical rows
  EXPECT_EQ(snr(rows({a, zero})), 0.0);     // a zero row
  EXPECT_EQ(snr(rows({zero})), 0.0);        // a lone zero row
  EXPECT_EQ(snr(rows({a, nan_row})), 0.0);  // NaN never becomes a finite SNR
  EXPECT_EQ(snr(rows({nan_row, a})), 0.0);
  EXPECT_EQ(snr(rows({inf_row})), 0.0);
  // Nearly parallel rows: not singular to 1e-12, but the SNR collapses (finite, >= 0).
  std::vector<cd> a2 = a;
  a2[1] += cd(1e-9, 0);
  const double near = snr(rows({a, a2}));
  EXPECT_TRUE(std::isfinite(near));
  EXPECT_GE(near, 0.0);
  EXPECT_LT(near, 1e-6 * snr(rows({a, b})));
}

TEST(Guards, ServeSplitsGroupsOfParallelOrNearlyParallelGtsAndStaysFinite) {
  // GTs 0 and 1 at one spot (identical channels), GT 2 one millimetre away (nearly parallel),
  // GT 3 elsewhere.
  const env::World w(los_only(4),
                     city::City(1000.0, {}, {{500, 500}, {500, 500}, {500.001, 500}, {560, 470}}));
  env::Env e(w.params, w.city, w.model);
  e.reset({0, {500, 500, 100}, 1});
  const auto& s = e.step({0, 0, 0});
  ASSERT_EQ(s.woken.size(), 4u);
  EXPECT_GE(s.groups, 3);  // no group holds two of GTs 0, 1, 2
  EXPECT_TRUE(std::isfinite(s.hover_s));
  EXPECT_TRUE(std::isfinite(s.reward));
  EXPECT_TRUE(std::isfinite(e.metrics().mission_time_s));
  EXPECT_TRUE(s.success);

  // A GT with a zero channel (an SNR gain of 0, which the environment never produces) is
  // grouped with no one; the others keep finite hover times, and its own is +inf, which
  // Env::step refuses to turn into a mission time.
  channel::ServiceWorkspace ws(4, 4);
  const Vec3 q{500, 500, 100};
  const int gts[] = {0, 3, 1};
  double rho1[3], gain[3];
  for (int i = 0; i < 3; ++i) rho1[i] = gain[i] = w.model.rho1_los_only(q, gts[i], true);
  gain[2] = 0;
  const std::vector<double> bits(4, 20e6);
  const auto r = channel::serve(w.model, ws, q, gts, rho1, gain, 3, 1, 1, bits.data(), 5e6);
  const int zg = ws.group_of[2];
  for (int i = 0; i < 2; ++i) {
    EXPECT_NE(ws.group_of[i], zg);
    EXPECT_TRUE(std::isfinite(ws.hover[ws.group_of[i]]));
  }
  EXPECT_EQ(ws.sizes[zg], 1);
  EXPECT_EQ(r.hover_s, kInf);
}

// (c) The reward is tanh(zeta / (2 K kappa_cov)): finite for any zeta, however extreme.
TEST(Guards, RewardStaysFiniteForExtremePheromone) {
  using env::pheromone_reward;
  EXPECT_EQ(pheromone_reward(0, 25, 10), 0.0);
  EXPECT_EQ(pheromone_reward(-1e300, 25, 10), -1.0);
  EXPECT_EQ(pheromone_reward(1e300, 25, 10), 1.0);
  EXPECT_EQ(pheromone_reward(-kInf, 25, 10), -1.0);
  EXPECT_EQ(pheromone_reward(kInf, 25, 10), 1.0);
  EXPECT_EQ(pheromone_reward(-1e6 * 12.0, 1, 10), -1.0);  // 1e6 steps of penalties
  EXPECT_EQ(pheromone_reward(-12, 1, 1e-300), -1.0);      // the ratio overflows to -inf
  // The logistic form overflows exp() long before: the reason for tanh.
  EXPECT_EQ(std::exp(1e300 / 500), kInf);

  // In the environment: a penalty of 1e307 per violation drives zeta to -inf within 20
  // steps; every reward and every state feature stays finite.
  auto p = los_only(1);
  p.mission.boundary_penalty = 1e307;
  p.mission.max_steps = 400;
  scenario::validate(p);
  const env::World w(p, city::City(1000.0, {}, {{900, 900}}));
  env::Env e(w.params, w.city, w.model);
  e.reset({0, {5, 5, 100}, 1});
  while (!e.done()) {
    const auto& s = e.step({20, kPi / 2, kPi});  // out of the area: cancelled every time
    ASSERT_TRUE(std::isfinite(s.reward)) << "step " << s.n;
    ASSERT_GE(s.reward, -1.0);
    for (float x : e.observation()) ASSERT_TRUE(std::isfinite(x)) << "step " << s.n;
  }
  EXPECT_EQ(e.zeta(), -kInf);
  EXPECT_EQ(e.last_step().reward, -1.0);
  EXPECT_EQ(e.observation().back(), static_cast<float>(-env::kZetaFeatureMax));
  EXPECT_EQ(e.metrics().violations, 400);
}

namespace {
// Flies two steps, then returns NaN: the harness must record a clear failure.
class NanPolicy final : public harness::Solver {
 public:
  NanPolicy() : set_("bad_policy") {}
  harness::Capabilities capabilities() const override { return {}; }
  harness::OptionSet& options() override { return set_; }
  harness::Summary prepare(const env::World&, const harness::Budget&) override { return {}; }
  harness::Episode episode(const env::World&, const env::Realization&) const override {
    harness::Episode ep;
    ep.policy = [](const env::Env& e) {
      return e.step_index() < 2 ? env::Action{10, kPi / 2, 0.5} : env::Action{kNan, 0, 0};
    };
    return ep;
  }

 private:
  harness::OptionSet set_;
};
}  // namespace

// (d) A policy that returns NaN fails its runs with a clear error; the summary of a solver
// with no successful run shows empty cells, never "nan".
TEST(Guards, NanPolicyFailsItsRunsAndNoTablePrintsNan) {
  if (!harness::registry().has("bad_policy"))
    harness::registry().add("bad_policy", "test: NaN at step 3",
                            [] { return std::make_unique<NanPolicy>(); });
  const auto dir = test::temp_dir();
  harness::CompareConfig cfg;
  auto p = scenario::load_scenario("");
  p.gts.count = 6;
  cfg.scenarios = {p};
  cfg.scenario_labels = {"K=6"};
  cfg.solvers = harness::parse_solver_list("bad_policy,scan");
  cfg.realizations = 4;
  cfg.jobs = 2;
  cfg.out_dir = dir;
  cfg.progress = false;
  const auto r = harness::run_compare(cfg);
  harness::write_outputs(cfg, r);
  ASSERT_EQ(r.summary.size(), 2u);
  EXPECT_EQ(r.summary[0].successes, 0);
  EXPECT_EQ(r.summary[1].successes, 4);

  const auto runs = test::read_csv_rows(dir + "/runs.csv");
  ASSERT_EQ(runs.size(), 1u + 8);
  for (size_t i = 1; i < runs.size(); ++i) {
    if (runs[i][3] != "bad_policy") continue;
    EXPECT_EQ(runs[i][9], "failed");
    EXPECT_EQ(runs[i][10], "policy returned a non-finite action at step 3");
    EXPECT_EQ(runs[i][11], "0");
    EXPECT_EQ(runs[i][13], "2");  // the two steps played before the NaN
    EXPECT_TRUE(std::isfinite(std::stod(runs[i][12])));
  }
  const auto sum = test::read_csv_rows(dir + "/summary.csv");
  ASSERT_EQ(sum.size(), 3u);
  ASSERT_EQ(sum[1][3], "bad_policy");
  EXPECT_EQ(sum[1][6], "0");      // successes
  for (int c = 10; c <= 19; ++c)  // mission time mean .. violations: over an empty set
    EXPECT_EQ(sum[1][c], "") << sum[0][c];
  EXPECT_EQ(sum[1][7], "0");  // success rate, and its Wilson interval from 0
  EXPECT_EQ(sum[1][8], "0");
  EXPECT_NE(sum[2][10], "");  // scan succeeded: its mean is there
  for (const char* f : {"runs.csv", "summary.csv", "summary.md", "meta.json"})
    EXPECT_FALSE(prints_non_finite(test::slurp(dir + "/" + f))) << f;
  EXPECT_NE(
      test::slurp(dir + "/summary.md").find("| K=6 | bad_policy | 4 | 0/4 [0.00, 0.49] | - |"),
      std::string::npos)
      << test::slurp(dir + "/summary.md");
}

TEST(Guards, StatisticsOfAnEmptySetAreNaNInMemoryAndEmptyInFiles) {
  const auto m = harness::mean_ci({});
  EXPECT_TRUE(std::isnan(m.mean));
  EXPECT_TRUE(std::isnan(m.ci.lo));
  EXPECT_TRUE(std::isnan(harness::quantile({}, 0.5)));
  const auto w = harness::wilson(0, 0);
  EXPECT_EQ(w.lo, 0.0);
  EXPECT_EQ(w.hi, 1.0);
  EXPECT_FALSE(prints_non_finite("infeasible, info, nan_policy"));
  EXPECT_TRUE(prints_non_finite("1,nan,2"));
  EXPECT_TRUE(prints_non_finite("| -inf |"));
}

// A diverged actor (NaN weights) stops training with a clear error, not a NaN step.
TEST(Guards, DivergedDdpgActorStopsTrainingWithAClearError) {
  const env::World w(scenario::parse_scenario(
      "[city]\narea_m = 300.0\nbuildings_per_km2 = 20.0\n[gts]\ncount = 2\n", "small"));
  ddpg::TrainOptions o;
  o.episodes = 3;
  o.eval_every = 0;
  o.agent.hidden = {8, 8};
  o.agent.batch_size = 8;
  o.agent.replay_capacity = 100;
  o.agent.warmup = 10;
  ddpg::Trainer t(w, o, 1);
  auto& params = const_cast<ddpg::Mlp&>(t.agent().actor()).params();
  params.setConstant(std::numeric_limits<float>::quiet_NaN());
  try {
    t.run(harness::Budget(), "", false);
    ADD_FAILURE() << "a NaN actor trained on";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("ddpg training diverged in episode 0, step 1"),
              std::string::npos)
        << e.what();
  }
}
