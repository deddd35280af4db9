// Refinement of a 25-GT route of the default scenario (paper city, los_only), per backend.
// Two starting routes: one hover point above each GT (25 points, single-user hovers) and
// greedy clusters of up to 4 GTs within 150 m (zero-forcing groups). Counters: the backend's
// iterations and evaluations, the exact mission cost before and after (s), repairs, and the
// fraction of the move the guard kept.
// Run: build/bench/bench_refine --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>

#include "../tests/refine_instances.hpp"
#include "refine/refine.hpp"
#include "tdctm/env/env.hpp"

using namespace tdctm;

namespace {

const std::vector<std::string> kBackends = {"ipopt", "nlopt", "nlopt_cobyla", "ceres"};

struct Fixture {
  std::unique_ptr<env::World> world;
  refine::RefineInput above, clustered;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture f;
    f.world = std::make_unique<env::World>(test::los_scenario(25, 1));
    const Vec3 start = env::make_realization(f.world->params, f.world->city, 0).start;
    f.above = test::above_each_gt(*f.world, start, 125);
    f.clustered = test::clusters(*f.world, start, 110, 150, 4, 1.0);
    return f;
  }();
  return f;
}

void BM_Refine(benchmark::State& st) {
  const auto& f = fixture();
  refine::RefineOptions o;
  o.backend = kBackends[st.range(0)];
  const auto& in = st.range(1) == 0 ? f.above : f.clustered;
  refine::RefineResult r;
  for (auto _ : st) {
    r = refine::refine(*f.world, in, o);
    benchmark::DoNotOptimize(r.points.data());
  }
  st.SetLabel(o.backend + (st.range(1) == 0 ? " above-each-GT" : " clusters") + " " + r.status);
  st.counters["points"] = static_cast<double>(in.points.size());
  st.counters["iterations"] = r.iterations;
  st.counters["evaluations"] = r.evaluations;
  st.counters["solves"] = r.solves;
  st.counters["solve_ms"] = 1e3 * r.solve_s;
  st.counters["cost_before_s"] = r.cost_before_s;
  st.counters["cost_after_s"] = r.cost_after_s;
  st.counters["stepped_before_s"] = r.stepped_cost_before_s;
  st.counters["stepped_after_s"] = r.stepped_cost_after_s;
  st.counters["objective_s"] = r.objective_s;
  st.counters["repaired"] = r.repaired;
  st.counters["kept"] = r.kept_fraction;
}

}  // namespace

BENCHMARK(BM_Refine)
    ->ArgNames({"backend", "route"})
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
