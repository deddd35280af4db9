// One DDPG (and TD3) update at the paper's sizes: state_dim 84 (K = 40), actions 3, hidden
// 200-200, batch 256, on 1 and 2 threads. Reports updates/s, the FLOP rate of the update's matrix
// products (counter "FLOP", shown as FLOP/s) and that rate as a fraction of the float32 peak of
// the cores used ("of_peak"; 166 GFLOP/s per core: AVX-512, 2 FMA pipes, 2.6 GHz).
//
// Threads come from Eigen::setNbThreads(), which the network module follows; without -fopenmp
// Eigen (and the module) run on one thread whatever is asked, and the label says "no-openmp".
// Results do not depend on the thread count (the products split at fixed column boundaries).
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <map>
#include <memory>
#include <vector>

#include "ddpg/agent.hpp"
#include "tdctm/util/rng.hpp"

namespace {

using tdctm::ddpg::AgentOptions;
using tdctm::ddpg::DdpgAgent;
using tdctm::ddpg::Variant;

constexpr double kPeakFlopsPerCore = 166e9;

// One agent per variant, its buffer filled past warm-up with random transitions.
DdpgAgent& agent_for(Variant variant) {
  static std::map<Variant, std::unique_ptr<DdpgAgent>> agents;
  auto& slot = agents[variant];
  if (!slot) {
    AgentOptions o;
    o.state_dim = 84;
    o.variant = variant;
    o.seed = 1;
    slot = std::make_unique<DdpgAgent>(o);
    tdctm::util::Rng rng(2);
    std::vector<float> s(84), a(3), s2(84);
    for (int i = 0; i < 4 * static_cast<int>(o.warmup); ++i) {
      for (auto& v : s) v = static_cast<float>(rng.normal());
      for (auto& v : a) v = static_cast<float>(rng.uniform(-1, 1));
      for (auto& v : s2) v = static_cast<float>(rng.normal());
      slot->store(s.data(), a.data(), static_cast<float>(rng.normal()), s2.data(),
                  rng.uniform() < 0.01);
    }
    for (int i = 0; i < 20; ++i) slot->update();  // warm caches and Adam state
  }
  return *slot;
}

void set_counters(benchmark::State& state, double flops_per_iteration, int threads) {
  using benchmark::Counter;
  state.counters["updates/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.counters["FLOP"] = Counter(flops_per_iteration, Counter::kIsIterationInvariantRate);
  state.counters["of_peak"] = Counter(flops_per_iteration / (kPeakFlopsPerCore * threads),
                                      Counter::kIsIterationInvariantRate);
  state.counters["threads"] = Eigen::nbThreads();
#ifdef _OPENMP
  state.SetLabel("openmp");
#else
  state.SetLabel("no-openmp");
#endif
}

// Args: threads, algorithm (0 ddpg, 1 td3, 2 sac).
void BM_Update(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  Eigen::setNbThreads(threads);
  const Variant kAlgorithms[] = {Variant::kDdpg, Variant::kTd3, Variant::kSac};
  DdpgAgent& agent = agent_for(kAlgorithms[state.range(1)]);
  for (auto _ : state) benchmark::DoNotOptimize(agent.update());
  set_counters(state, agent.flops_per_update(), Eigen::nbThreads());
}
BENCHMARK(BM_Update)
    ->ArgNames({"threads", "algorithm"})
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({1, 1})
    ->Args({2, 1})
    ->Args({1, 2})
    ->Args({2, 2})
    ->UseRealTime()
    ->MinTime(2.0)
    ->Unit(benchmark::kMillisecond);

// The dominant product alone (hidden layer forward, 200x256x200): what the kernel reaches.
void BM_GemmHidden(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  Eigen::setNbThreads(threads);
  using tdctm::ddpg::Index;
  using tdctm::ddpg::Matrix;
  const Index m = 200, n = 256, k = 200;
  const Matrix a = Matrix::Random(m, k), b = Matrix::Random(k, n);
  Matrix c = Matrix::Zero(m, n);
  tdctm::ddpg::GemmScratch scratch;
  scratch.reserve(tdctm::ddpg::gemm_scratch_floats(m, n, k));
  for (auto _ : state) {
    tdctm::ddpg::gemm_accumulate(m, n, k, a.data(), m, false, b.data(), k, false, c.data(), m,
                                 scratch);
    benchmark::ClobberMemory();
  }
  set_counters(state, 2.0 * m * n * k, Eigen::nbThreads());
  state.counters.erase("updates/s");
}
BENCHMARK(BM_GemmHidden)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
