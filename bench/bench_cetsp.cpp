// The close-enough TSP solver (plan/cetsp.hpp) per instance size, on random planar instances
// shaped like Mennell's (targets in a 200 x 200 square, radii 2 to 8, depot in the middle): the
// convex step of one visiting order (every disk visited, in the order of the centres' angle
// about the depot), and a whole solve of a fixed number of rounds. The tour length is a
// counter, so quality and speed read side by side.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "tdctm/plan/cetsp.hpp"
#include "tdctm/util/rng.hpp"

namespace {

tdctm::scenario::CetspInstance instance(int n, std::uint64_t seed = 2024) {
  tdctm::util::Rng rng(seed);
  tdctm::scenario::CetspInstance in;
  in.depot_x = in.depot_y = 100;
  for (int i = 0; i < n; ++i) in.disks.push_back({rng.uniform(0, 200), rng.uniform(0, 200), rng.uniform(2, 8)});
  return in;
}

void BM_CetspTouchPoints(benchmark::State& state) {
  const auto in = instance(static_cast<int>(state.range(0)));
  std::vector<int> seq(in.disks.size());
  std::iota(seq.begin(), seq.end(), 0);
  auto angle = [&](int k) { return std::atan2(in.disks[k].y - 100, in.disks[k].x - 100); };
  std::sort(seq.begin(), seq.end(), [&](int a, int b) { return angle(a) < angle(b); });
  std::vector<tdctm::plan::Pt2> pts;
  double len = 0;
  for (auto _ : state) {
    len = tdctm::plan::touch_points(in, seq, pts, 1e-7);
    benchmark::DoNotOptimize(pts.data());
  }
  state.counters["length"] = len;
}
BENCHMARK(BM_CetspTouchPoints)->Arg(32)->Arg(128)->Arg(512)->Unit(benchmark::kMicrosecond);

void BM_CetspSolve(benchmark::State& state) {
  const auto in = instance(static_cast<int>(state.range(0)));
  tdctm::plan::CetspOptions o;
  o.rounds = 50;
  o.time_limit_s = 1e9;
  double len = 0;
  for (auto _ : state) {
    const auto r = tdctm::plan::solve_cetsp(in, o);
    benchmark::DoNotOptimize(r.points.data());
    len = r.length;
  }
  state.counters["length"] = len;
}
BENCHMARK(BM_CetspSolve)->Arg(32)->Arg(128)->Arg(512)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
