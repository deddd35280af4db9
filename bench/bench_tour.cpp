// Open-path tour building and the ant colony on random 3D instances (1 km square, 75-125 m
// altitude, as in the scenarios). Each run reports the tour cost as a counter, so quality and
// speed can be read side by side.
#include <benchmark/benchmark.h>

#include <vector>

#include "aco/colony.hpp"
#include "tdctm/plan/tour.hpp"
#include "tdctm/util/rng.hpp"

namespace {

using tdctm::plan::CostMatrix;

CostMatrix instance(int n, std::uint64_t seed = 2024) {
  tdctm::util::Rng rng(seed);
  auto draw = [&] {
    return tdctm::plan::Point3{rng.uniform(0, 1000), rng.uniform(0, 1000), rng.uniform(75, 125)};
  };
  const tdctm::plan::Point3 start = draw();
  std::vector<tdctm::plan::Point3> pts;
  for (int i = 0; i < n; ++i) pts.push_back(draw());
  return CostMatrix::from_points(start, pts);
}

void run_tour(benchmark::State& state, const tdctm::plan::TourOptions& opt) {
  const CostMatrix c = instance(static_cast<int>(state.range(0)));
  double cost = 0.0;
  for (auto _ : state) {
    const tdctm::plan::TourResult r = tdctm::plan::solve_tour(c, opt);
    benchmark::DoNotOptimize(r.order.data());
    cost = r.cost;
  }
  state.counters["cost_m"] = cost;
}

void BM_BuildTour(benchmark::State& state) { run_tour(state, {}); }
BENCHMARK(BM_BuildTour)->Arg(10)->Arg(25)->Arg(40)->Arg(100)->Unit(benchmark::kMicrosecond);

// Iterated local search: 50 double-bridge kicks after the first descent.
void BM_BuildTourKicks(benchmark::State& state) {
  tdctm::plan::TourOptions opt;
  opt.perturbations = 50;
  run_tour(state, opt);
}
BENCHMARK(BM_BuildTourKicks)->Arg(25)->Arg(40)->Arg(100)->Unit(benchmark::kMillisecond);

void run_colony(benchmark::State& state, const tdctm::aco::ColonyOptions& opt) {
  const CostMatrix c = instance(static_cast<int>(state.range(0)));
  double cost = 0.0;
  for (auto _ : state) {
    const tdctm::aco::ColonyResult r = tdctm::aco::solve_colony(c, opt);
    benchmark::DoNotOptimize(r.order.data());
    cost = r.cost;
  }
  state.counters["cost_m"] = cost;
}

void BM_ColonyAcs(benchmark::State& state) { run_colony(state, {}); }
BENCHMARK(BM_ColonyAcs)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);

void BM_ColonyAcsLocalSearch(benchmark::State& state) {
  tdctm::aco::ColonyOptions opt;
  opt.local_search = true;
  run_colony(state, opt);
}
BENCHMARK(BM_ColonyAcsLocalSearch)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);

void BM_ColonyMmas(benchmark::State& state) {
  tdctm::aco::ColonyOptions opt;
  opt.variant = "mmas";
  opt.rho = 0.02;
  run_colony(state, opt);
}
BENCHMARK(BM_ColonyMmas)->Arg(25)->Arg(40)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
