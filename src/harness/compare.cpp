#include "tdctm/harness/compare.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <memory>
#include <mutex>
#include <thread>

#include "tdctm/harness/stats.hpp"

namespace tdctm::harness {

namespace {

std::string now_iso() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// A progress bar on stderr: done/total, rate and time left.
class ProgressBar {
 public:
  ProgressBar(bool on, std::string what, size_t total)
      : on_(on), what_(std::move(what)), total_(total), start_(Clock::now()) {}
  void tick() {
    const size_t d = ++done_;
    if (!on_) return;
    std::lock_guard<std::mutex> lk(m_);
    const double el = seconds_since(start_);
    if (d != total_ && el - last_ < 0.2) return;
    last_ = el;
    const int width = 30;
    const int fill = static_cast<int>(width * d / std::max<size_t>(1, total_));
    const double left = d ? el / d * (total_ - d) : 0;
    std::fprintf(stderr, "\r%s [%.*s%*s] %zu/%zu runs  %.1f s  ~%.0f s left ", what_.c_str(), fill,
                 "==============================", width - fill, "", d, total_, el, left);
    if (d == total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  bool on_;
  std::string what_;
  size_t total_;
  std::atomic<size_t> done_{0};
  Clock::time_point start_;
  double last_ = -1;
  std::mutex m_;
};

void run_one(const env::World& w, const Solver& solver, env::Env& e, RunRecord& rec) {
  const auto real = env::make_realization(w.params, w.city, rec.realization);
  rec.start = real.start;
  rec.fading_seed = real.fading_seed;
  e.reset(real);  // a failure before the first step reports this episode's zeros
  try {
    const auto t0 = Clock::now();
    Episode ep = solver.episode(w, real);
    rec.plan_s = seconds_since(t0);
    if (ep.plan_s > 0) rec.plan_s = ep.plan_s;
    long decisions = 0;
    double decide_s = 0;
    const auto t1 = Clock::now();
    auto timed = [&](const env::Env& x) {
      const auto a = Clock::now();
      const env::Action act = ep.policy(x);
      decide_s += seconds_since(a);
      ++decisions;
      // Numerical guard: a policy's NaN never reaches the environment unnoticed.
      if (!std::isfinite(act.v) || !std::isfinite(act.phi) || !std::isfinite(act.theta))
        throw std::runtime_error("policy returned a non-finite action at step " +
                                 std::to_string(x.step_index() + 1));
      return act;
    };
    auto res = env::rollout(e, real, timed);
    rec.act_s = seconds_since(t1);
    rec.decision_us = decisions ? 1e6 * decide_s / decisions : 0;
    rec.metrics = res.metrics;
    rec.trajectory = std::move(res.trajectory);
  } catch (const std::exception& ex) {
    rec.status = "failed";
    rec.error = ex.what();
    rec.metrics = e.metrics();
    rec.metrics.success = false;
  }
}

SummaryRow summarise(const std::vector<RunRecord>& runs, int sc, int so, double prepare_s) {
  SummaryRow s;
  s.scenario = sc;
  s.solver = so;
  std::vector<double> times, dist, hover, steps, viol, plan, dec;
  for (const auto& r : runs) {
    if (r.scenario != sc || r.solver != so) continue;
    ++s.runs;
    plan.push_back(r.plan_s);
    dec.push_back(r.decision_us);
    if (!r.success()) continue;
    ++s.successes;
    times.push_back(r.metrics.mission_time_s);
    dist.push_back(r.metrics.flight_distance_m);
    hover.push_back(r.metrics.hover_time_s);
    steps.push_back(r.metrics.steps);
    viol.push_back(r.metrics.violations);
  }
  s.success_rate = s.runs ? double(s.successes) / s.runs : 0;
  const auto w = wilson(s.successes, s.runs);
  s.success_lo = w.lo;
  s.success_hi = w.hi;
  const auto m = mean_ci(times);
  s.time_mean = m.mean;
  s.time_lo = m.ci.lo;
  s.time_hi = m.ci.hi;
  s.time_median = quantile(times, 0.5);
  s.time_q1 = quantile(times, 0.25);
  s.time_q3 = quantile(times, 0.75);
  s.distance_mean = mean_ci(dist).mean;
  s.hover_mean = mean_ci(hover).mean;
  s.steps_mean = mean_ci(steps).mean;
  s.violations_mean = mean_ci(viol).mean;
  s.prepare_s = prepare_s;
  s.plan_s_mean = mean_ci(plan).mean;
  s.decision_us_mean = mean_ci(dec).mean;
  return s;
}

}  // namespace

CompareResult run_compare(const CompareConfig& cfg) {
  CompareResult out;
  out.started = now_iso();
  const int hw = std::max(1u, std::thread::hardware_concurrency());
  out.threads = cfg.jobs > 0 ? cfg.jobs : hw;
  const int nsol = static_cast<int>(cfg.solvers.size());
  for (size_t sc = 0; sc < cfg.scenarios.size(); ++sc) {
    auto params = cfg.scenarios[sc];
    params.mission.realizations = cfg.realizations;
    const env::World world(params);
    out.scenario_hashes.push_back(world.hash);
    out.world_hashes.push_back(world.world_hash);
    std::vector<std::unique_ptr<Solver>> solvers;
    auto& recs = out.solvers.emplace_back();
    const bool tall = world.city.max_height_m() >= params.uav.z_min_m;
    for (const auto& spec : cfg.solvers) {
      SolverRecord rec;
      rec.spec = spec;
      auto s = registry().create(spec);
      rec.options = s->options().to_json();
      rec.caps = s->capabilities();
      if (tall && !rec.caps.handles_tall_buildings && cfg.progress)
        std::fprintf(stderr,
                     "[%s] note: roofs reach the flight band and %s does not plan around "
                     "buildings; the environment checks only where each step lands, so its "
                     "path may cross buildings between steps\n",
                     cfg.scenario_labels[sc].c_str(), spec.label().c_str());
      if (cfg.progress)
        std::fprintf(stderr, "[%s] preparing %s ...\n", cfg.scenario_labels[sc].c_str(),
                     spec.label().c_str());
      const auto t0 = Clock::now();
      try {
        Budget budget(cfg.prepare_time_s);
        rec.summary = s->prepare(world, budget);
      } catch (const std::exception& e) {
        rec.summary.status = Status::kFailed;
        rec.summary.message = e.what();
      }
      rec.summary.wall_s = seconds_since(t0);
      if (cfg.progress)
        std::fprintf(stderr, "[%s] %s: %s\n", cfg.scenario_labels[sc].c_str(),
                     spec.label().c_str(), rec.summary.brief().c_str());
      recs.push_back(std::move(rec));
      solvers.push_back(std::move(s));
    }
    // Every (solver, realization) pair is one job; results land at fixed indices.
    const size_t first = out.runs.size();
    const size_t njobs = static_cast<size_t>(nsol) * cfg.realizations;
    out.runs.resize(first + njobs);
    for (int so = 0; so < nsol; ++so)
      for (int r = 0; r < cfg.realizations; ++r) {
        auto& rec = out.runs[first + static_cast<size_t>(so) * cfg.realizations + r];
        rec.scenario = static_cast<int>(sc);
        rec.solver = so;
        rec.realization = r;
      }
    ProgressBar bar(cfg.progress, "[" + cfg.scenario_labels[sc] + "]", njobs);
    std::atomic<size_t> next{0};
    auto worker = [&] {
      env::Env e(world.params, world.city, world.model);
      for (size_t i; (i = next.fetch_add(1)) < njobs;) {
        auto& rec = out.runs[first + i];
        const auto& sr = recs[rec.solver];
        if (sr.summary.status == Status::kFailed || sr.summary.status == Status::kInfeasible) {
          rec.status = "failed";
          rec.error = std::string("preparation ") + to_string(sr.summary.status) + ": " +
                      sr.summary.message;
          const auto real = env::make_realization(world.params, world.city, rec.realization);
          rec.start = real.start;
          rec.fading_seed = real.fading_seed;
        } else {
          run_one(world, *solvers[rec.solver], e, rec);
        }
        bar.tick();
      }
    };
    const int nthreads = std::min<int>(out.threads, static_cast<int>(std::max<size_t>(1, njobs)));
    std::vector<std::thread> pool;
    for (int t = 1; t < nthreads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    for (int so = 0; so < nsol; ++so)
      out.summary.push_back(summarise(out.runs, static_cast<int>(sc), so, recs[so].summary.wall_s));
  }
  out.finished = now_iso();
  return out;
}

std::string summary_markdown(const CompareConfig& cfg, const CompareResult& r) {
  std::string s;
  char buf[512];
  s += "| scenario | solver | runs | success (95 % CI) | mission time s: mean [95 % CI] | "
       "median (IQR) | distance m | hover s | steps | violations | prepare s | decision us |\n";
  s += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& row : r.summary) {
    const auto& label = cfg.scenario_labels[row.scenario];
    const auto& solver = r.solvers[row.scenario][row.solver].spec.label();
    if (row.successes == 0) {
      std::snprintf(buf, sizeof buf,
                    "| %s | %s | %d | %d/%d [%.2f, %.2f] | - | - | - | - | - | - | %.2f | %.1f |\n",
                    label.c_str(), solver.c_str(), row.runs, row.successes, row.runs,
                    row.success_lo, row.success_hi, row.prepare_s, row.decision_us_mean);
    } else {
      std::snprintf(buf, sizeof buf,
                    "| %s | %s | %d | %d/%d [%.2f, %.2f] | %.1f [%.1f, %.1f] | %.1f (%.1f-%.1f) | "
                    "%.0f | %.1f | %.1f | %.2f | %.2f | %.1f |\n",
                    label.c_str(), solver.c_str(), row.runs, row.successes, row.runs,
                    row.success_lo, row.success_hi, row.time_mean, row.time_lo, row.time_hi,
                    row.time_median, row.time_q1, row.time_q3, row.distance_mean, row.hover_mean,
                    row.steps_mean, row.violations_mean, row.prepare_s, row.decision_us_mean);
    }
    s += buf;
  }
  return s;
}

}  // namespace tdctm::harness
