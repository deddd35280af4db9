// Hot paths of the simulator: one LoS query, one environment step, building a belief.
// Run: build/bench/bench_env --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>
#include <numbers>

#include "tdctm/env/belief.hpp"
#include "tdctm/plan/coverage.hpp"
#include "tdctm/plan/sight.hpp"
#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/scenario/load.hpp"
#include "tdctm/util/rng.hpp"

using namespace tdctm;

namespace {
struct World {
  scenario::Params p;
  std::unique_ptr<city::City> city;
  std::unique_ptr<channel::ChannelModel> model;
};

World make_world(int k, int buildings, bool rician) {
  World w;
  w.p = scenario::load_scenario("");
  w.p.gts.count = k;
  w.p.city.buildings_per_km2 = buildings;
  w.p.channel.fading = rician ? scenario::Fading::kRician : scenario::Fading::kLosOnly;
  w.city = std::make_unique<city::City>(w.p);
  w.model = std::make_unique<channel::ChannelModel>(w.p, *w.city);
  return w;
}
}  // namespace

static void BM_LosQuery(benchmark::State& st) {
  const auto w = make_world(25, static_cast<int>(st.range(0)), true);
  util::Rng r(1);
  std::vector<std::pair<Vec3, Vec3>> segs(4096);
  for (auto& s : segs) {
    s.first = {r.uniform(0, 1000), r.uniform(0, 1000), 0};
    s.second = {s.first.x + r.uniform(-200, 200), s.first.y + r.uniform(-200, 200),
                r.uniform(75, 125)};
  }
  size_t i = 0, vis = 0;
  for (auto _ : st) {
    const auto& s = segs[i++ & 4095];
    vis += w.city->los(s.first, s.second);
  }
  benchmark::DoNotOptimize(vis);
  st.SetItemsProcessed(st.iterations());
}
BENCHMARK(BM_LosQuery)->Arg(144)->Arg(2500);

// Steps a UAV wandering through w's city (a fixed pseudo-random action sequence) once per
// benchmark iteration; the episode restarts when done. Returns how many moves were cancelled.
static double wander(benchmark::State& st, const World& w) {
  env::Env e(w.p, *w.city, *w.model);
  int ep = 0;
  e.reset(env::make_realization(w.p, *w.city, ep));
  util::Rng r(7);
  std::vector<env::Action> acts(1024);
  for (auto& a : acts) a = {r.uniform(10, 20), r.uniform(1.2, 1.9), r.uniform(0, 6.28)};
  size_t i = 0;
  double cancelled = 0;
  for (auto _ : st) {
    const auto& s = e.step(acts[i++ & 1023]);
    cancelled += !s.moved;
    if (s.done) e.reset(env::make_realization(w.p, *w.city, ++ep));
  }
  st.SetItemsProcessed(st.iterations());
  return cancelled;
}

// One environment step; items/s = environment steps per second on one core.
static void BM_EnvStep(benchmark::State& st) {
  wander(st, make_world(static_cast<int>(st.range(0)), static_cast<int>(st.range(1)),
                        st.range(2) != 0));
}
BENCHMARK(BM_EnvStep)
    ->ArgNames({"K", "buildings", "rician"})
    ->Args({10, 144, 1})
    ->Args({40, 144, 1})
    ->Args({200, 144, 1})
    ->Args({40, 2500, 1})
    ->Args({10, 144, 0})
    ->Args({40, 144, 0})
    ->Args({200, 144, 0})
    ->Args({40, 2500, 0});

// The same in the high-rise preset, where roofs reach the flight band: every move's segment is
// checked against the buildings (Env::admissible_move), and many moves are cancelled.
static void BM_EnvStepHighRise(benchmark::State& st) {
  World w;
  w.p = scenario::load_scenario("");
  scenario::apply_preset(w.p, "high-rise");
  w.p.gts.count = static_cast<int>(st.range(0));
  w.city = std::make_unique<city::City>(w.p);
  w.model = std::make_unique<channel::ChannelModel>(w.p, *w.city);
  // Share of the steps whose move was cancelled.
  st.counters["cancelled"] = benchmark::Counter(wander(st, w), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_EnvStepHighRise)->ArgName("K")->Arg(40);

// Building a belief (docs/model.md section 10): the believed parameters from the truth (every
// error of a perturbed map and of the GT positions) and the believed world (city grid,
// channel model), per K.
static void BM_BelievedWorld(benchmark::State& st) {
  auto p = scenario::load_scenario("");
  p.gts.count = static_cast<int>(st.range(0));
  p.belief.drop = 0.25;
  p.belief.add = 0.25;
  p.belief.height_sigma = 0.3;
  p.belief.shift_sigma_m = 10;
  p.belief.gt_sigma_m = 25;
  const env::World truth(p);
  for (auto _ : st) {
    const env::World told(env::believed_params(truth.params, truth.city));
    benchmark::DoNotOptimize(told.city.buildings().size());
  }
}
BENCHMARK(BM_BelievedWorld)->ArgName("K")->Arg(10)->Arg(25)->Arg(40)->Unit(benchmark::kMicrosecond);

// The line-of-sight probability tables of a planner told no map: the model world (the sight
// rule of city/los_probability.hpp on the map-less city) and the coverage regions built in it
// (every GT's nodes at ompl's 5 m grid, one thread), per K.
static void BM_LosProbabilityCoverage(benchmark::State& st) {
  auto p = scenario::load_scenario("");
  p.gts.count = static_cast<int>(st.range(0));
  p.belief.map = scenario::BeliefMap::kNone;
  const env::World truth(p);
  const auto told = env::believed_world(truth);
  plan::CoverageOptions o;
  o.threads = 1;
  for (auto _ : st) {
    auto sight = std::make_shared<plan::BelievedSight>(
        told->city.gts(), city::LosProbability(told->params.city), 0.8);
    const env::World model(told->params, told->city.with_sight(sight));
    const plan::Coverage cov(model, o);
    benchmark::DoNotOptimize(cov.region_nodes(0));
  }
}
BENCHMARK(BM_LosProbabilityCoverage)->ArgName("K")->Arg(10)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
