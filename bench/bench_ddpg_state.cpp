// The general actor's state: Learner::observe with the shipped recipe's options
// (state=nearest, 8 listed, rotate, path, approach, lookahead) in the paper's city, with the
// open path of nearest neighbour + 2-opt (path_exact = 0) or exact while at most 14 GTs are
// unserved (path_exact = 14), and with that, the spot tour while at most 10 are (path_cover =
// 10, the shipped flight), at K = 10 / 25 / 40. Each iteration flies whole missions with a
// fixed controller (u = (1, 0, 0) in the turned frame: a full step toward the first listed
// GT's approach point), observing before every step, so the exact path's and the spot tour's
// table builds (one per mission; at K = 10 one per world, whose 25 missions start with the same
// 10 GTs unserved) are amortized as in a real flight, and the path memo does not answer for
// repeated states. Reported: time per observe ("per_decision") and the steps flown; the
// network's forward pass is not included (bench_ddpg_update measures the network).
#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <vector>

#include "ddpg/learner.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/scenario/load.hpp"

namespace {

using namespace tdctm;

const env::World& paper_world(int k) {
  static std::map<int, std::unique_ptr<env::World>> worlds;
  auto& w = worlds[k];
  if (!w)
    w = std::make_unique<env::World>(
        scenario::parse_scenario("[gts]\ncount = " + std::to_string(k) + "\n", "paper"));
  return *w;
}

// Args: K, path_exact, path_cover.
void BM_GeneralObserve(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const auto& w = paper_world(k);
  ddpg::LearnerOptions o;
  o.state = ddpg::StateKind::kNearest;
  o.nearest = 8;
  o.action = ddpg::ActionKind::kCartesian;
  o.rotate = o.path = o.approach = o.lookahead = o.stay_inside = true;
  o.path_exact = static_cast<int>(state.range(1));
  o.path_cover = static_cast<int>(state.range(2));
  const ddpg::Learner l(w.params, o);
  env::Env e(w.params, w.city, w.model);
  std::vector<float> s(l.state_dim(k));
  const float u[3] = {1.0f, 0.0f, 0.0f};
  long decisions = 0, missions = 0;
  int realization = 0;
  for (auto _ : state) {
    e.reset(env::make_realization(w.params, w.city, realization++ % 25));
    ++missions;
    while (!e.done()) {
      l.observe(e, s.data());
      benchmark::DoNotOptimize(s.data());
      ++decisions;
      e.step(l.action(e, u));
    }
  }
  using benchmark::Counter;
  // Seconds per decision (printed with an SI prefix, e.g. 27.8u).
  state.counters["per_decision"] = Counter(static_cast<double>(decisions), Counter::kIsRate | Counter::kInvert);
  state.counters["steps/mission"] = static_cast<double>(decisions) / std::max(1L, missions);
}
BENCHMARK(BM_GeneralObserve)
    ->ArgNames({"K", "path_exact", "path_cover"})
    ->Args({10, 0, 0})->Args({10, 14, 0})->Args({10, 14, 10})
    ->Args({25, 0, 0})->Args({25, 14, 0})->Args({25, 14, 10})
    ->Args({40, 0, 0})->Args({40, 14, 0})->Args({40, 14, 10})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
