// Training throughput at the paper's K = 25 (state 54, hidden 200-200, batch 256): environment
// steps and network updates per second of the whole loop (acting with noise, stepping, storing,
// updating), with 1 or 4 environments stepped together (ddpg:envs) on 1 or 2 threads.
// Each iteration is one round (envs episodes side by side, up to 200 steps each). The trainer
// is warmed past the replay warm-up first, so every joint step makes one update.
//
// From these figures: the paper's 8000 episodes of up to 200 steps (1.6 M steps at most, fewer
// once missions succeed) take about 1.6e6 / (steps/s) seconds.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <map>
#include <memory>

#include "ddpg/trainer.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/scenario/load.hpp"

namespace {

using namespace tdctm;

const env::World& paper_world() {
  static const env::World w(scenario::parse_scenario("[gts]\ncount = 25\n", "paper K=25"));
  return w;
}

ddpg::Trainer& trainer_for(int envs) {
  static std::map<int, std::unique_ptr<ddpg::Trainer>> trainers;
  auto& slot = trainers[envs];
  if (!slot) {
    ddpg::TrainOptions o;
    o.episodes = 100000000;
    o.eval_every = 0;
    o.envs = envs;
    slot = std::make_unique<ddpg::Trainer>(paper_world(), o, 1);
    // Past the 2000-transition warm-up (10 episodes of 200 steps) and one round more.
    slot->run(harness::Budget(harness::Budget::kNoTimeLimit, 12 + envs), "", false);
  }
  return *slot;
}

// Args: threads, envs.
void BM_Train(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const int envs = static_cast<int>(state.range(1));
  Eigen::setNbThreads(threads);
  auto& t = trainer_for(envs);
  long steps = 0, updates = 0;
  for (auto _ : state) {
    const size_t before = t.log().size();
    const auto u0 = t.agent().num_updates();
    t.run(harness::Budget(harness::Budget::kNoTimeLimit, envs), "", false);
    for (size_t i = before; i < t.log().size(); ++i) steps += t.log()[i].steps;
    updates += t.agent().num_updates() - u0;
  }
  using benchmark::Counter;
  state.counters["steps/s"] = Counter(static_cast<double>(steps), Counter::kIsRate);
  state.counters["updates/s"] = Counter(static_cast<double>(updates), Counter::kIsRate);
  state.counters["threads"] = Eigen::nbThreads();
}
BENCHMARK(BM_Train)
    ->ArgNames({"threads", "envs"})
    ->Args({1, 1})
    ->Args({2, 1})
    ->Args({1, 4})
    ->Args({2, 4})
    ->UseRealTime()
    ->MinTime(5.0)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
