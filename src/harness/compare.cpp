#include "tdctm/harness/compare.hpp"

#include "tdctm/harness/bound.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <memory>
#include <mutex>
#include <thread>

#include "journal.hpp"
#include "tdctm/harness/mpi.hpp"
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
  ProgressBar(bool on, std::string what, size_t total, size_t done = 0)
      : on_(on), what_(std::move(what)), total_(total), first_(done), done_(done),
        start_(Clock::now()) {}
  // A bar left unfinished (an interrupt) gets its line ended, so later messages start afresh.
  ~ProgressBar() {
    if (on_ && last_ >= 0 && done_ != total_) std::fputc('\n', stderr);
  }
  void tick() {
    const size_t d = ++done_;
    if (!on_) return;
    std::lock_guard<std::mutex> lk(m_);
    const double el = seconds_since(start_);
    if (d != total_ && el - last_ < 0.2) return;
    last_ = el;
    const int width = 30;
    const int fill = static_cast<int>(width * d / std::max<size_t>(1, total_));
    const double left = d > first_ ? el / (d - first_) * (total_ - d) : 0;
    std::fprintf(stderr, "\r%s [%.*s%*s] %zu/%zu runs  %.1f s  ~%.0f s left ", what_.c_str(), fill,
                 "==============================", width - fill, "", d, total_, el, left);
    if (d == total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  bool on_;
  std::string what_;
  size_t total_, first_;  // first_: runs done before this process (resume)
  std::atomic<size_t> done_;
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
  std::vector<double> times, dist, hover, steps, viol, plan, dec, bound, ratio, energy;
  for (const auto& r : runs) {
    if (r.scenario != sc || r.solver != so) continue;
    ++s.runs;
    bound.push_back(r.lower_bound_s);
    plan.push_back(r.plan_s);
    dec.push_back(r.decision_us);
    if (!r.success()) continue;
    ++s.successes;
    times.push_back(r.metrics.mission_time_s);
    dist.push_back(r.metrics.flight_distance_m);
    hover.push_back(r.metrics.hover_time_s);
    steps.push_back(r.metrics.steps);
    viol.push_back(r.metrics.violations);
    ratio.push_back(r.ratio_to_bound());
    energy.push_back(r.metrics.energy_j);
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
  s.energy_mean = mean_ci(energy).mean;
  s.prepare_s = prepare_s;
  s.plan_s_mean = mean_ci(plan).mean;
  s.decision_us_mean = mean_ci(dec).mean;
  s.bound_mean = mean_ci(bound).mean;
  s.ratio_mean = mean_ci(ratio).mean;
  return s;
}

}  // namespace

std::string journal_path(const std::string& out_dir) {
  return (std::filesystem::path(out_dir) / ".partial" / "runs.jsonl").string();
}

CompareResult run_compare(const CompareConfig& cfg) {
  CompareResult out;
  out.started = now_iso();
  const int hw = std::max(1u, std::thread::hardware_concurrency());
  out.threads = cfg.jobs > 0 ? cfg.jobs : hw;
  const int nsol = static_cast<int>(cfg.solvers.size());
  out.total_runs = cfg.scenarios.size() * static_cast<size_t>(nsol) * cfg.realizations;

  // What makes this comparison itself: a journal of another one is refused on resume.
  std::vector<scenario::Params> params = cfg.scenarios;
  nlohmann::json identity;
  identity["realizations"] = cfg.realizations;
  auto& id_sc = identity["scenarios"] = nlohmann::json::array();
  for (size_t sc = 0; sc < params.size(); ++sc) {
    params[sc].mission.realizations = cfg.realizations;
    id_sc.push_back({{"label", cfg.scenario_labels[sc]},
                     {"hash", scenario::scenario_hash(params[sc])}});
  }
  auto& id_so = identity["solvers"] = nlohmann::json::array();
  for (const auto& spec : cfg.solvers)
    id_so.push_back(
        {{"label", spec.label()}, {"options", registry().create(spec)->options().to_json()}});
  // Under MPI (harness/mpi.hpp) every rank runs this function with the same configuration;
  // rank 0 alone keeps the journal, hands the units out and gathers the results; the other
  // ranks follow the same steps (the same farms and broadcasts, in the same order).
  const int my_rank = mpi::rank();
  out.mpi_ranks = mpi::size();
  const bool lead = my_rank == 0;
  const bool progress = cfg.progress && lead;
  std::unique_ptr<detail::Journal> journal;
  std::string setup_error;
  if (lead) {
    try {
      if (!cfg.out_dir.empty()) {
        const std::string jp = journal_path(cfg.out_dir);
        if (cfg.resume) {
          journal = detail::Journal::resume(jp, identity);
          if (!journal->started().empty()) out.started = journal->started();
          std::fprintf(stderr, "resuming: %zu of %zu runs already done in %s\n",
                       journal->runs().size(), out.total_runs, jp.c_str());
        } else {
          if (std::filesystem::exists(jp))
            std::fprintf(stderr,
                         "note: replacing the journal of an earlier, unfinished comparison in %s "
                         "(--resume would have continued it)\n",
                         jp.c_str());
          journal = detail::Journal::create(jp, identity, out.started);
        }
      } else if (cfg.resume) {
        throw ResumeError("--resume needs the output folder of the interrupted comparison");
      }
    } catch (const ResumeError& e) {
      setup_error = e.what();
    }
  }
  // A refused resume stops every rank, not rank 0 alone.
  setup_error = detail::broadcast(nlohmann::json(setup_error)).get<std::string>();
  if (!setup_error.empty()) throw ResumeError(setup_error);

  // Phase 1, every scenario: its world, its solvers, what the journal holds, and the
  // preparations still to do. All preparations of the sweep form one farm, so that the
  // trainings of different scenarios go to different ranks.
  const size_t nsc = cfg.scenarios.size();
  struct Scene {
    std::unique_ptr<env::World> world;
    std::vector<std::unique_ptr<Solver>> solvers;
    std::vector<std::unique_ptr<std::once_flag>> prepared;  // this rank's copy is prepared
    std::vector<std::vector<const RunRecord*>> done;        // [solver][realization]
  };
  std::vector<Scene> scenes(nsc);
  std::vector<int> prep_units;  // sc * nsol + so
  for (size_t sc = 0; sc < nsc; ++sc) {
    auto& S = scenes[sc];
    S.world = std::make_unique<env::World>(params[sc]);
    const auto& world = *S.world;
    out.scenario_hashes.push_back(world.hash);
    out.world_hashes.push_back(world.world_hash);
    auto& recs = out.solvers.emplace_back();
    const bool tall = world.city.max_height_m() >= params[sc].uav.z_min_m;
    S.done.assign(nsol, std::vector<const RunRecord*>(cfg.realizations));
    for (int so = 0; so < nsol && journal; ++so)
      for (int r = 0; r < cfg.realizations; ++r)
        if (auto it = journal->runs().find({world.hash, cfg.solvers[so].label(), r});
            it != journal->runs().end())
          S.done[so][r] = &it->second;
    for (int so = 0; so < nsol; ++so) {
      const auto& spec = cfg.solvers[so];
      SolverRecord rec;
      rec.spec = spec;
      auto sv = registry().create(spec);
      rec.options = sv->options().to_json();
      rec.caps = sv->capabilities();
      if (tall && !rec.caps.handles_tall_buildings && progress)
        std::fprintf(stderr,
                     "[%s] note: roofs reach the flight band and %s does not plan around "
                     "buildings; the environment checks only where each step lands, so its "
                     "path may cross buildings between steps\n",
                     cfg.scenario_labels[sc].c_str(), spec.label().c_str());
      // Every run of this solver is in the journal, and so is its preparation: nothing to do.
      const bool all_done = std::all_of(S.done[so].begin(), S.done[so].end(),
                                        [](const RunRecord* x) { return x != nullptr; });
      const Summary* prep = nullptr;
      if (journal)
        if (auto it = journal->preparations().find({world.hash, spec.label()});
            it != journal->preparations().end())
          prep = &it->second;
      if (all_done && prep) {
        rec.summary = *prep;
        if (progress)
          std::fprintf(stderr, "[%s] %s: every run in the journal\n",
                       cfg.scenario_labels[sc].c_str(), spec.label().c_str());
      } else if (lead) {
        prep_units.push_back(static_cast<int>(sc) * nsol + so);
      }
      recs.push_back(std::move(rec));
      S.solvers.push_back(std::move(sv));
      S.prepared.push_back(std::make_unique<std::once_flag>());
    }
  }
  // A rank prepares a solver when it gets its preparation unit, or else before its first run
  // of it (a trained actor is then found in the cache that the preparing rank filled).
  auto prepare_here = [&](size_t sc, int so) {
    const auto t0 = Clock::now();
    Summary sm;
    try {
      Budget budget(cfg.prepare_time_s);
      sm = scenes[sc].solvers[so]->prepare(*scenes[sc].world, budget);
    } catch (const std::exception& e) {
      sm.status = Status::kFailed;
      sm.message = e.what();
    }
    sm.wall_s = seconds_since(t0);
    return sm;
  };
  // (One preparation at a time per rank: a preparation may use threads of its own.)
  detail::farm(
      0, prep_units, 1,
      [&](int u, int) {
        const size_t sc = static_cast<size_t>(u / nsol);
        const int so = u % nsol;
        if (progress)
          std::fprintf(stderr, "[%s] preparing %s ...\n", cfg.scenario_labels[sc].c_str(),
                       cfg.solvers[so].label().c_str());
        Summary sm;
        std::call_once(*scenes[sc].prepared[so], [&] { sm = prepare_here(sc, so); });
        return detail::summary_json(out.scenario_hashes[sc], cfg.solvers[so].label(), sm);
      },
      [&](int u, int rank, const nlohmann::json& j) {
        const size_t sc = static_cast<size_t>(u / nsol);
        auto& rec = out.solvers[sc][u % nsol];
        rec.summary = detail::summary_of(j);
        rec.rank = rank;
        if (journal) journal->add_preparation(out.scenario_hashes[sc], rec.spec.label(), rec.summary);
        if (progress)
          std::fprintf(stderr, "[%s] %s: %s%s\n", cfg.scenario_labels[sc].c_str(),
                       rec.spec.label().c_str(), rec.summary.brief().c_str(),
                       out.mpi_ranks > 1 ? (" (rank " + std::to_string(rank) + ")").c_str() : "");
      },
      interrupted);
  // Every rank learns every preparation's outcome (a failed one fails its runs) and whether
  // rank 0 was interrupted (an interrupted preparation may have been cut short: neither kept
  // nor used).
  {
    nlohmann::json st = nlohmann::json::array();
    if (lead)
      for (size_t sc = 0; sc < nsc; ++sc)
        for (const auto& rec : out.solvers[sc])
          st.push_back(detail::summary_json(out.scenario_hashes[sc], rec.spec.label(), rec.summary));
    const auto all = detail::broadcast({{"summaries", st}, {"interrupted", interrupted()}});
    if (all.at("interrupted").get<bool>() || interrupted()) out.interrupted = true;
    if (!lead && !out.interrupted)
      for (size_t sc = 0; sc < nsc; ++sc)
        for (int so = 0; so < nsol; ++so)
          out.solvers[sc][so].summary = detail::summary_of(all.at("summaries").at(sc * nsol + so));
    // What a preparation says it flies is what the row records (Summary::decided_by).
    for (auto& recs : out.solvers)
      for (auto& rec : recs) {
        const auto& x = rec.summary.extra;
        if (x.contains("flown_options") && x["flown_options"].is_object())
          rec.options = x["flown_options"];
        if (x.contains("uses_city_map") && x["uses_city_map"].is_boolean())
          rec.caps.uses_city_map = x["uses_city_map"].get<bool>();
      }
  }

  // Phase 2, scenario by scenario: the runs, one farm each.
  size_t processed = 0;  // scenarios whose runs are in out.runs
  for (size_t sc = 0; sc < nsc && !out.interrupted; ++sc, ++processed) {
    const auto& world = *scenes[sc].world;
    auto& S = scenes[sc];
    auto& recs = out.solvers[sc];
    // Every (solver, realization) pair is one unit; results land at fixed indices.
    const size_t first = out.runs.size();
    const size_t njobs = static_cast<size_t>(nsol) * cfg.realizations;
    out.runs.resize(first + njobs);
    std::vector<unsigned char> finished(njobs, 0);
    std::vector<int> todo;
    for (int so = 0; so < nsol; ++so)
      for (int r = 0; r < cfg.realizations; ++r) {
        const size_t i = static_cast<size_t>(so) * cfg.realizations + r;
        auto& rec = out.runs[first + i];
        if (S.done[so][r]) {
          rec = *S.done[so][r];
          finished[i] = 1;
          ++out.reused_runs;
        } else if (lead) {
          todo.push_back(static_cast<int>(i));
        }
        rec.scenario = static_cast<int>(sc);
        rec.solver = so;
        rec.realization = r;
      }
    {
      ProgressBar bar(progress, "[" + cfg.scenario_labels[sc] + "]", njobs,
                      lead ? njobs - todo.size() : 0);
      std::vector<std::unique_ptr<env::Env>> envs;
      for (int t = 0; t < out.threads; ++t)
        envs.push_back(std::make_unique<env::Env>(world.params, world.city, world.model));
      detail::farm(
          static_cast<int>(1 + sc), todo, out.threads,
          [&](int i, int slot) {
            RunRecord rec;
            rec.scenario = static_cast<int>(sc);
            rec.solver = i / cfg.realizations;
            rec.realization = i % cfg.realizations;
            rec.rank = my_rank;
            const auto& sr = recs[rec.solver];
            if (sr.summary.status == Status::kFailed || sr.summary.status == Status::kInfeasible) {
              rec.status = "failed";
              rec.error = std::string("preparation ") + to_string(sr.summary.status) + ": " +
                          sr.summary.message;
              const auto real = env::make_realization(world.params, world.city, rec.realization);
              rec.start = real.start;
              rec.fading_seed = real.fading_seed;
            } else {
              std::call_once(*S.prepared[rec.solver], [&] { (void)prepare_here(sc, rec.solver); });
              run_one(world, *S.solvers[rec.solver], *envs[slot], rec);
            }
            return detail::run_json(world.hash, cfg.solvers[rec.solver].label(), rec);
          },
          [&](int i, int, const nlohmann::json& j) {
            auto& rec = out.runs[first + i];
            rec = detail::run_of(j);
            rec.scenario = static_cast<int>(sc);
            rec.solver = i / cfg.realizations;
            finished[i] = 1;
            if (journal) journal->add_run_json(j);  // run_json of this very record
            bar.tick();
          },
          interrupted);
      const bool stop = detail::broadcast(nlohmann::json(interrupted())).get<bool>();
      if (stop || interrupted()) out.interrupted = true;
    }
    if (out.interrupted) {
      // Keep only the finished runs of this scenario.
      std::vector<RunRecord> kept;
      for (size_t i = 0; i < njobs; ++i)
        if (finished[i]) kept.push_back(std::move(out.runs[first + i]));
      out.runs.resize(first);
      for (auto& k : kept) out.runs.push_back(std::move(k));
      ++processed;
      break;
    }
    if (!lead) continue;  // the other ranks' part of this scenario is done
    // The lower bound of each realization (one per realization, shared by the solvers), and the
    // check that no run beat it: a run below its bound means the bound is wrong, never the run.
    {
      std::vector<double> lb(cfg.realizations);
      const WakeShadows shadows(world);
      for (int r = 0; r < cfg.realizations; ++r)
        lb[r] = mission_lower_bound(world, env::make_realization(world.params, world.city, r),
                                    &shadows).time_s;
      for (size_t i = first; i < out.runs.size(); ++i) {
        auto& rec = out.runs[i];
        rec.lower_bound_s = lb[rec.realization];
        if (rec.success() && rec.metrics.mission_time_s < rec.lower_bound_s * (1 - 1e-12))
          std::fprintf(stderr,
                       "tdctm: warning: %s, %s, realization %d: mission time %.17g s is below "
                       "the lower bound %.17g s (a bug in harness/bound.cpp; please report)\n",
                       cfg.scenario_labels[sc].c_str(), cfg.solvers[rec.solver].label().c_str(),
                       rec.realization, rec.metrics.mission_time_s, rec.lower_bound_s);
      }
    }
    for (int so = 0; so < nsol; ++so)
      out.summary.push_back(summarise(out.runs, static_cast<int>(sc), so, recs[so].summary.wall_s));
  }
  if (out.interrupted) {
    // Runs of later scenarios that the journal holds count as finished too.
    out.finished_runs = out.runs.size();
    if (journal)
      for (const auto& [key, r] : journal->runs()) {
        const auto& h = std::get<0>(key);
        bool seen = false;
        for (size_t sc = 0; sc < processed; ++sc) seen = seen || out.scenario_hashes[sc] == h;
        if (!seen) ++out.finished_runs;
      }
    out.summary.clear();
  }
  out.finished = now_iso();
  return out;
}

std::string summary_markdown(const CompareConfig& cfg, const CompareResult& r) {
  std::string s;
  char buf[512];
  s += "| scenario | solver | runs | success (95 % CI) | mission time s: mean [95 % CI] | "
       "median (IQR) | distance m | hover s | energy kJ | steps | violations | prepare s | "
       "decision us | x bound |\n";
  s += "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const auto& row : r.summary) {
    const auto& label = cfg.scenario_labels[row.scenario];
    const auto& solver = r.solvers[row.scenario][row.solver].spec.label();
    if (row.successes == 0) {
      std::snprintf(buf, sizeof buf,
                    "| %s | %s | %d | %d/%d [%.2f, %.2f] | - | - | - | - | - | - | - | %.2f | %.1f | - |\n",
                    label.c_str(), solver.c_str(), row.runs, row.successes, row.runs,
                    row.success_lo, row.success_hi, row.prepare_s, row.decision_us_mean);
    } else {
      std::snprintf(buf, sizeof buf,
                    "| %s | %s | %d | %d/%d [%.2f, %.2f] | %.1f [%.1f, %.1f] | %.1f (%.1f-%.1f) | "
                    "%.0f | %.1f | %.1f | %.1f | %.2f | %.2f | %.1f | %.2f |\n",
                    label.c_str(), solver.c_str(), row.runs, row.successes, row.runs,
                    row.success_lo, row.success_hi, row.time_mean, row.time_lo, row.time_hi,
                    row.time_median, row.time_q1, row.time_q3, row.distance_mean, row.hover_mean,
                    row.energy_mean / 1000, row.steps_mean, row.violations_mean, row.prepare_s, row.decision_us_mean,
                    row.ratio_mean);
    }
    s += buf;
  }
  // The lower bound of each scenario: the mean over its realizations.
  for (size_t sc = 0; sc < cfg.scenarios.size(); ++sc)
    for (const auto& row : r.summary)
      if (row.scenario == static_cast<int>(sc)) {
        std::snprintf(buf, sizeof buf,
                      "| %s | lower bound (harness/bound.hpp) | %d | - | %.1f | - | - | - | - | - "
                      "| - | - | - | 1.00 |\n",
                      cfg.scenario_labels[sc].c_str(), row.runs, row.bound_mean);
        s += buf;
        break;
      }
  // What decided each row: one line per solver (per scenario where it differs).
  std::string decided;
  for (size_t so = 0; so < cfg.solvers.size(); ++so) {
    bool same = true;
    for (size_t sc = 1; sc < r.solvers.size(); ++sc)
      same = same && r.solvers[sc][so].summary.decided_by == r.solvers[0][so].summary.decided_by;
    for (size_t sc = 0; sc < r.solvers.size(); ++sc) {
      const auto& rec = r.solvers[sc][so];
      if (!rec.summary.decided_by.empty())
        decided += "| " + rec.spec.label() + " | " +
                   (same ? std::string("every scenario") : cfg.scenario_labels[sc]) + " | " +
                   rec.summary.decided_by + " | " +
                   (rec.caps.uses_city_map ? "yes" : "no") + " |\n";
      if (same) break;
    }
  }
  if (!decided.empty())
    s += "\n| solver | where | what decided | reads the city map |\n| --- | --- | --- | --- |\n" +
         decided;
  return s;
}

}  // namespace tdctm::harness
