// Planning time per realization of the `ompl` solver's hover planner (the iterated local search
// of plan/hover.hpp at its defaults, with the exact search and windows the solver adds, and
// without the search) and of the harness's lower bound, on the
// paper's city for K = 10, 25, 40 and the first realizations of `compare`. The plan's cost
// (flight / v_max + hover, s) is reported as a counter, so speed and quality read side by side.
// BM_OmplMission: the whole `ompl` solver per realization in the rician mode (its plan, the
// route, and the rollout with the replans made during the flight), with and without replanning:
// all the planning a realization costs, and the mission time it buys (rollout on and off).
// BM_OmplBeliefMission: the same under a belief (docs/model.md section 10), planned in the
// believed world and flown in the truth, with replan_effort full and adaptive: what the replans
// of a mission whose model is stated or found wrong cost, and the mission time they buy.
// BM_Rollout: plan/rollout.hpp on the search's route from the start (the ompl solver's margin,
// 0.5 dB), with the los_only flight before and after as counters.
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "tdctm/env/belief.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/bound.hpp"
#include "tdctm/harness/solver.hpp"
#include "tdctm/plan/coverage.hpp"
#include "tdctm/plan/hover.hpp"
#include "tdctm/plan/rollout.hpp"
#include "tdctm/scenario/load.hpp"

namespace {

using namespace tdctm;
constexpr int kRealizations = 5;  // each iteration plans the first 5 realizations of compare

struct Setup {
  scenario::Params p;
  std::unique_ptr<env::World> w;
  std::unique_ptr<plan::Coverage> cov;
  std::unique_ptr<plan::HoverPlanner> hp;
  std::unique_ptr<plan::HoverPlanner> hp_exact;  // with ompl's exact search and windows
};

// The solver's own settings (ompl's defaults: 1 dB margin, 5 m grid, 2 m clearance).
Setup& setup(int K) {
  static std::map<int, Setup> cache;
  auto& s = cache[K];
  if (!s.w) {
    s.p = scenario::load_scenario("");
    s.p.gts.count = K;
    s.w = std::make_unique<env::World>(s.p);
    plan::CoverageOptions co;
    co.clearance_m = 2.0;
    s.cov = std::make_unique<plan::Coverage>(*s.w, co);
    s.hp = std::make_unique<plan::HoverPlanner>(*s.w, *s.cov);
    plan::HoverOptions ho;
    ho.exact_max_gts = 10;
    ho.exact_window_gts = 6;
    s.hp_exact = std::make_unique<plan::HoverPlanner>(*s.w, *s.cov, ho);
  }
  return s;
}

void BM_HoverPlan(benchmark::State& state, int ils, bool exact) {
  auto& s = setup(static_cast<int>(state.range(0)));
  const auto& hp = exact ? *s.hp_exact : *s.hp;
  double cost = 0, flown = 0;
  for (auto _ : state) {
    cost = flown = 0;
    for (int r = 0; r < kRealizations; ++r) {
      const Vec3 start = env::make_realization(s.p, s.w->city, r).start;
      const auto plan = hp.plan(start, ils);
      cost += plan.cost_s() / kRealizations;
      benchmark::DoNotOptimize(plan.points.data());
      state.PauseTiming();
      plan::Route route;
      for (const auto& h : plan.points) route.push_back({h.position, h.gts});
      flown += plan::fly_los_only(*s.w, start, route).mission_time_s / kRealizations;
      state.ResumeTiming();
    }
  }
  state.counters["plan_cost_s"] = cost;  // the straight-line model's cost
  state.counters["flown_s"] = flown;     // the los_only flight of the plan's route
  state.counters["s_per_realization"] = benchmark::Counter(
      static_cast<double>(state.iterations() * kRealizations),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_LowerBound(benchmark::State& state) {
  auto& s = setup(static_cast<int>(state.range(0)));
  double lb = 0;
  for (auto _ : state) {
    lb = 0;
    for (int r = 0; r < kRealizations; ++r)
      lb += harness::mission_lower_bound(*s.w, env::make_realization(s.p, s.w->city, r)).time_s /
            kRealizations;
  }
  state.counters["bound_s"] = lb;
  state.counters["s_per_realization"] = benchmark::Counter(
      static_cast<double>(state.iterations() * kRealizations),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_Rollout(benchmark::State& state) {
  auto& s = setup(static_cast<int>(state.range(0)));
  std::vector<plan::Route> routes;
  std::vector<Vec3> starts;
  double before = 0, after = 0;
  for (int r = 0; r < kRealizations; ++r) {
    starts.push_back(env::make_realization(s.p, s.w->city, r).start);
    plan::Route route;
    for (const auto& h : s.hp->plan(starts.back()).points) route.push_back({h.position, h.gts});
    before += plan::fly_los_only(*s.w, starts.back(), route).mission_time_s / kRealizations;
    routes.push_back(std::move(route));
  }
  plan::RolloutOptions ro;
  ro.wake_margin_db = 0.5;
  for (auto _ : state) {
    after = 0;
    for (int r = 0; r < kRealizations; ++r) {
      const auto out = plan::rollout_route(*s.w, plan::LosStart{starts[r], {}, 0}, routes[r], ro);
      state.PauseTiming();
      after += plan::fly_los_only(*s.w, starts[r], out).mission_time_s / kRealizations;
      state.ResumeTiming();
    }
  }
  state.counters["flown_before_s"] = before;
  state.counters["flown_after_s"] = after;
  state.counters["s_per_realization"] = benchmark::Counter(
      static_cast<double>(state.iterations() * kRealizations),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_OmplMission(benchmark::State& state, bool replan, bool rollout) {
  auto& s = setup(static_cast<int>(state.range(0)));
  auto ompl = harness::registry().create(
      {"ompl", {{"replan", replan ? "true" : "false"}, {"rollout", rollout ? "fading" : "false"}}});
  ompl->prepare(*s.w, harness::Budget());
  env::Env e(s.w->params, s.w->city, s.w->model);
  double t = 0;
  for (auto _ : state) {
    t = 0;
    for (int r = 0; r < kRealizations; ++r) {
      const auto real = env::make_realization(s.p, s.w->city, r);
      t += env::rollout(e, real, ompl->episode(*s.w, real).policy).metrics.mission_time_s /
           kRealizations;
    }
  }
  state.counters["mission_time_s"] = t;
  state.counters["s_per_realization"] = benchmark::Counter(
      static_cast<double>(state.iterations() * kRealizations),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// belief: 0 = GTs +-50 m, 1 = no map, 2 = half the buildings missing.
void BM_OmplBeliefMission(benchmark::State& state, int belief, const char* effort) {
  const int K = static_cast<int>(state.range(0));
  auto p = scenario::load_scenario("");
  p.gts.count = K;
  if (belief == 0) p.belief.gt_sigma_m = 50;
  if (belief == 1) p.belief.map = scenario::BeliefMap::kNone;
  if (belief == 2) p.belief.drop = 0.5;
  const env::World truth(p);
  const auto told = env::believed_world(truth);
  auto ompl = harness::registry().create({"ompl", {{"replan_effort", effort}}});
  ompl->prepare(*told, harness::Budget());
  env::Env e(truth.params, truth.city, truth.model);
  env::Env seen(told->params, told->city, told->model);
  double t = 0;
  for (auto _ : state) {
    t = 0;
    for (int r = 0; r < kRealizations; ++r) {
      const auto real = env::make_realization(truth.params, truth.city, r);
      auto policy = ompl->episode(*told, real).policy;
      e.reset(real);
      auto follow = [&](const env::Env& x) {
        seen.follow(x);
        return policy(seen);
      };
      t += env::rollout(e, real, follow).metrics.mission_time_s / kRealizations;
    }
  }
  state.counters["mission_time_s"] = t;
  state.counters["s_per_realization"] = benchmark::Counter(
      static_cast<double>(state.iterations() * kRealizations),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

}  // namespace

BENCHMARK_CAPTURE(BM_HoverPlan, search_exact, -1, true)->Arg(10)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_HoverPlan, search, -1, false)->Arg(10)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_HoverPlan, rounds_only, 0, false)->Arg(10)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplMission, replan, true, true)->Arg(10)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplMission, replan_no_rollout, true, false)->Arg(10)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplMission, no_replan, false, true)->Arg(10)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplBeliefMission, gt50_full, 0, "full")->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplBeliefMission, gt50_adaptive, 0, "adaptive")->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplBeliefMission, no_map_full, 1, "full")->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplBeliefMission, no_map_adaptive, 1, "adaptive")->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplBeliefMission, drop50_full, 2, "full")->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OmplBeliefMission, drop50_adaptive, 2, "adaptive")->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Rollout)->Arg(10)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LowerBound)->Arg(10)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
