#include "tdctm/harness/compare.hpp"

#include "tdctm/env/belief.hpp"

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

// One run: the solver makes its policy in the world it was told (`told`), and the run is
// flown and scored in the truth `w` (env e). When the two differ, the policy is given an
// environment of the told world that follows what the UAV observes in the truth
// (Env::follow): its position, the step, which GTs woke and were served; never the truth's
// buildings or GT positions.
void run_one(const env::World& w, const env::World& told, const Solver& solver, env::Env& e,
             RunRecord& rec) {
  const auto real = env::make_realization(w.params, w.city, rec.realization);
  rec.start = real.start;
  rec.fading_seed = real.fading_seed;
  e.reset(real);  // a failure before the first step reports this episode's zeros
  std::unique_ptr<env::Env> seen;
  if (&told != &w) {
    seen = std::make_unique<env::Env>(told.params, told.city, told.model);
    seen->follow(e);
  }
  try {
    const auto t0 = Clock::now();
    Episode ep = solver.episode(told, real);
    rec.plan_s = seconds_since(t0);
    if (ep.plan_s > 0) rec.plan_s = ep.plan_s;
    long decisions = 0;
    double decide_s = 0;
    const auto t1 = Clock::now();
    auto timed = [&](const env::Env& x) {
      const auto a = Clock::now();
      if (seen) seen->follow(x);
      const env::Action act = ep.policy(seen ? *seen : x);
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

namespace {

// One comparison, as named steps over shared state: its identity and journal, every
// scenario's world and solvers, the preparations (one farm over all scenarios), then each
// scenario's runs (one farm each), their lower bounds and summaries. Under MPI
// (harness/mpi.hpp) every rank runs the same steps with the same configuration; rank 0 alone
// keeps the journal, hands the units out and gathers the results; the other ranks follow the
// same farms and broadcasts in the same order.
class Comparison {
 public:
  explicit Comparison(const CompareConfig& cfg)
      : cfg_(cfg), nsol_(static_cast<int>(cfg.solvers.size())), nsc_(cfg.scenarios.size()) {}

  CompareResult run() {
    out_.started = now_iso();
    const int hw = std::max(1u, std::thread::hardware_concurrency());
    out_.threads = cfg_.jobs > 0 ? cfg_.jobs : hw;
    out_.total_runs = cfg_.scenarios.size() * static_cast<size_t>(nsol_) * cfg_.realizations;
    my_rank_ = mpi::rank();
    out_.mpi_ranks = mpi::size();
    lead_ = my_rank_ == 0;
    progress_ = cfg_.progress && lead_;
    open_journal(identity());
    set_up_scenes();
    prepare_all();
    share_preparations();
    size_t processed = 0;  // scenarios whose runs are in out_.runs
    for (size_t sc = 0; sc < nsc_ && !out_.interrupted; ++sc, ++processed)
      if (!run_scenario(sc)) {
        ++processed;
        break;
      }
    if (out_.interrupted) count_finished(processed);
    out_.finished = now_iso();
    return std::move(out_);
  }

 private:
  struct Scene {
    std::unique_ptr<env::World> world;   // the truth: every run is flown and scored in it
    std::unique_ptr<env::World> belief;  // what the solvers are told, when not the truth
    const env::World& told() const { return belief ? *belief : *world; }
    std::vector<std::unique_ptr<Solver>> solvers;
    std::vector<std::unique_ptr<std::once_flag>> prepared;  // this rank's copy is prepared
    std::vector<std::vector<const RunRecord*>> done;        // [solver][realization]
  };

  // What makes this comparison itself: a journal of another one is refused on resume.
  nlohmann::json identity() {
    params_ = cfg_.scenarios;
    nlohmann::json id;
    id["realizations"] = cfg_.realizations;
    auto& id_sc = id["scenarios"] = nlohmann::json::array();
    for (size_t sc = 0; sc < params_.size(); ++sc) {
      params_[sc].mission.realizations = cfg_.realizations;
      id_sc.push_back({{"label", cfg_.scenario_labels[sc]},
                       {"hash", scenario::scenario_hash(params_[sc])}});
    }
    auto& id_so = id["solvers"] = nlohmann::json::array();
    for (const auto& spec : cfg_.solvers)
      id_so.push_back(
          {{"label", spec.label()}, {"options", registry().create(spec)->options().to_json()}});
    return id;
  }

  // Rank 0 opens (or resumes) the journal; a refused resume stops every rank, not rank 0
  // alone.
  void open_journal(const nlohmann::json& identity) {
    std::string setup_error;
    if (lead_) {
      try {
        if (!cfg_.out_dir.empty()) {
          const std::string jp = journal_path(cfg_.out_dir);
          if (cfg_.resume) {
            journal_ = detail::Journal::resume(jp, identity);
            if (!journal_->started().empty()) out_.started = journal_->started();
            std::fprintf(stderr, "resuming: %zu of %zu runs already done in %s\n",
                         journal_->runs().size(), out_.total_runs, jp.c_str());
          } else {
            if (std::filesystem::exists(jp))
              std::fprintf(stderr,
                           "note: replacing the journal of an earlier, unfinished comparison in %s "
                           "(--resume would have continued it)\n",
                           jp.c_str());
            journal_ = detail::Journal::create(jp, identity, out_.started);
          }
        } else if (cfg_.resume) {
          throw ResumeError("--resume needs the output folder of the interrupted comparison");
        }
      } catch (const ResumeError& e) {
        setup_error = e.what();
      }
    }
    setup_error = detail::broadcast(nlohmann::json(setup_error)).get<std::string>();
    if (!setup_error.empty()) throw ResumeError(setup_error);
  }

  // Phase 1, every scenario: its world, its solvers, what the journal holds, and the
  // preparations still to do. All preparations of the sweep form one farm, so that the
  // trainings of different scenarios go to different ranks.
  void set_up_scenes() {
    scenes_.resize(nsc_);
    for (size_t sc = 0; sc < nsc_; ++sc) {
      auto& S = scenes_[sc];
      S.world = std::make_unique<env::World>(params_[sc]);
      const auto& world = *S.world;
      S.belief = env::believed_world(world);
      out_.scenario_hashes.push_back(world.hash);
      out_.world_hashes.push_back(world.world_hash);
      out_.belief_labels.push_back(scenario::belief_label(params_[sc].belief));
      out_.belief_hashes.push_back(scenario::belief_hash(params_[sc]));
      out_.belief_world_hashes.push_back(S.told().world_hash);
      auto& recs = out_.solvers.emplace_back();
      const bool tall = world.city.max_height_m() >= params_[sc].uav.z_min_m;
      S.done.assign(nsol_, std::vector<const RunRecord*>(cfg_.realizations));
      for (int so = 0; so < nsol_ && journal_; ++so)
        for (int r = 0; r < cfg_.realizations; ++r)
          if (auto it = journal_->runs().find({world.hash, cfg_.solvers[so].label(), r});
              it != journal_->runs().end())
            S.done[so][r] = &it->second;
      for (int so = 0; so < nsol_; ++so) {
        const auto& spec = cfg_.solvers[so];
        SolverRecord rec;
        rec.spec = spec;
        auto sv = registry().create(spec);
        rec.options = sv->options().to_json();
        rec.caps = sv->capabilities();
        if (tall && !rec.caps.handles_tall_buildings && progress_)
          std::fprintf(stderr,
                       "[%s] note: roofs reach the flight band and %s does not plan around "
                       "buildings; the environment checks only where each step lands, so its "
                       "path may cross buildings between steps\n",
                       cfg_.scenario_labels[sc].c_str(), spec.label().c_str());
        // Every run of this solver is in the journal, and so is its preparation: nothing to do.
        const bool all_done = std::all_of(S.done[so].begin(), S.done[so].end(),
                                          [](const RunRecord* x) { return x != nullptr; });
        const Summary* prep = nullptr;
        if (journal_)
          if (auto it = journal_->preparations().find({world.hash, spec.label()});
              it != journal_->preparations().end())
            prep = &it->second;
        if (all_done && prep) {
          rec.summary = *prep;
          if (progress_)
            std::fprintf(stderr, "[%s] %s: every run in the journal\n",
                         cfg_.scenario_labels[sc].c_str(), spec.label().c_str());
        } else if (lead_) {
          prep_units_.push_back(static_cast<int>(sc) * nsol_ + so);
        }
        recs.push_back(std::move(rec));
        S.solvers.push_back(std::move(sv));
        S.prepared.push_back(std::make_unique<std::once_flag>());
      }
    }
  }

  // A rank prepares a solver when it gets its preparation unit, or else before its first run
  // of it (a trained actor is then found in the cache that the preparing rank filled).
  Summary prepare_here(size_t sc, int so) {
    const auto t0 = Clock::now();
    Summary sm;
    try {
      Budget budget(cfg_.prepare_time_s);
      sm = scenes_[sc].solvers[so]->prepare(scenes_[sc].told(), budget);
    } catch (const std::exception& e) {
      sm.status = Status::kFailed;
      sm.message = e.what();
    }
    sm.wall_s = seconds_since(t0);
    return sm;
  }

  // The preparation farm (one preparation at a time per rank: a preparation may use threads
  // of its own).
  void prepare_all() {
    detail::farm(
        0, prep_units_, 1,
        [&](int u, int) {
          const size_t sc = static_cast<size_t>(u / nsol_);
          const int so = u % nsol_;
          if (progress_)
            std::fprintf(stderr, "[%s] preparing %s ...\n", cfg_.scenario_labels[sc].c_str(),
                         cfg_.solvers[so].label().c_str());
          Summary sm;
          std::call_once(*scenes_[sc].prepared[so], [&] { sm = prepare_here(sc, so); });
          return detail::summary_json(out_.scenario_hashes[sc], cfg_.solvers[so].label(), sm);
        },
        [&](int u, int rank, const nlohmann::json& j) {
          const size_t sc = static_cast<size_t>(u / nsol_);
          auto& rec = out_.solvers[sc][u % nsol_];
          rec.summary = detail::summary_of(j);
          rec.rank = rank;
          if (journal_) journal_->add_preparation(out_.scenario_hashes[sc], rec.spec.label(), rec.summary);
          if (progress_)
            std::fprintf(stderr, "[%s] %s: %s%s\n", cfg_.scenario_labels[sc].c_str(),
                         rec.spec.label().c_str(), rec.summary.brief().c_str(),
                         out_.mpi_ranks > 1 ? (" (rank " + std::to_string(rank) + ")").c_str() : "");
        },
        interrupted);
  }

  // Every rank learns every preparation's outcome (a failed one fails its runs) and whether
  // rank 0 was interrupted (an interrupted preparation may have been cut short: neither kept
  // nor used).
  void share_preparations() {
    nlohmann::json st = nlohmann::json::array();
    if (lead_)
      for (size_t sc = 0; sc < nsc_; ++sc)
        for (const auto& rec : out_.solvers[sc])
          st.push_back(detail::summary_json(out_.scenario_hashes[sc], rec.spec.label(), rec.summary));
    const auto all = detail::broadcast({{"summaries", st}, {"interrupted", interrupted()}});
    if (all.at("interrupted").get<bool>() || interrupted()) out_.interrupted = true;
    if (!lead_ && !out_.interrupted)
      for (size_t sc = 0; sc < nsc_; ++sc)
        for (int so = 0; so < nsol_; ++so)
          out_.solvers[sc][so].summary = detail::summary_of(all.at("summaries").at(sc * nsol_ + so));
    // What a preparation says it flies is what the row records (Summary::decided_by).
    for (auto& recs : out_.solvers)
      for (auto& rec : recs) {
        const auto& x = rec.summary.extra;
        if (x.contains("flown_options") && x["flown_options"].is_object())
          rec.options = x["flown_options"];
        if (x.contains("uses_city_map") && x["uses_city_map"].is_boolean())
          rec.caps.uses_city_map = x["uses_city_map"].get<bool>();
      }
  }

  // Phase 2, one scenario: its (solver, realization) units, one farm; then, on rank 0, the
  // lower bounds and the summaries. False when interrupted (the scenario's finished runs are
  // kept).
  bool run_scenario(size_t sc) {
    auto& S = scenes_[sc];
    // Every (solver, realization) pair is one unit; results land at fixed indices.
    const size_t first = out_.runs.size();
    const size_t njobs = static_cast<size_t>(nsol_) * cfg_.realizations;
    out_.runs.resize(first + njobs);
    std::vector<unsigned char> finished(njobs, 0);
    std::vector<int> todo;
    for (int so = 0; so < nsol_; ++so)
      for (int r = 0; r < cfg_.realizations; ++r) {
        const size_t i = static_cast<size_t>(so) * cfg_.realizations + r;
        auto& rec = out_.runs[first + i];
        if (S.done[so][r]) {
          rec = *S.done[so][r];
          finished[i] = 1;
          ++out_.reused_runs;
        } else if (lead_) {
          todo.push_back(static_cast<int>(i));
        }
        rec.scenario = static_cast<int>(sc);
        rec.solver = so;
        rec.realization = r;
      }
    farm_runs(sc, first, todo, finished);
    if (out_.interrupted) {
      // Keep only the finished runs of this scenario.
      std::vector<RunRecord> kept;
      for (size_t i = 0; i < njobs; ++i)
        if (finished[i]) kept.push_back(std::move(out_.runs[first + i]));
      out_.runs.resize(first);
      for (auto& k : kept) out_.runs.push_back(std::move(k));
      return false;
    }
    if (!lead_) return true;  // the other ranks' part of this scenario is done
    bound_runs(sc, first);
    for (int so = 0; so < nsol_; ++so)
      out_.summary.push_back(
          summarise(out_.runs, static_cast<int>(sc), so, out_.solvers[sc][so].summary.wall_s));
    return true;
  }

  // The run farm of one scenario: each unit runs on a thread of some rank with its own env.
  void farm_runs(size_t sc, size_t first, const std::vector<int>& todo,
                 std::vector<unsigned char>& finished) {
    auto& S = scenes_[sc];
    const auto& world = *S.world;
    auto& recs = out_.solvers[sc];
    const size_t njobs = finished.size();
    ProgressBar bar(progress_, "[" + cfg_.scenario_labels[sc] + "]", njobs,
                    lead_ ? njobs - todo.size() : 0);
    std::vector<std::unique_ptr<env::Env>> envs;
    for (int t = 0; t < out_.threads; ++t)
      envs.push_back(std::make_unique<env::Env>(world.params, world.city, world.model));
    detail::farm(
        static_cast<int>(1 + sc), todo, out_.threads,
        [&](int i, int slot) {
          RunRecord rec;
          rec.scenario = static_cast<int>(sc);
          rec.solver = i / cfg_.realizations;
          rec.realization = i % cfg_.realizations;
          rec.rank = my_rank_;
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
            run_one(world, S.told(), *S.solvers[rec.solver], *envs[slot], rec);
          }
          return detail::run_json(world.hash, cfg_.solvers[rec.solver].label(), rec);
        },
        [&](int i, int, const nlohmann::json& j) {
          auto& rec = out_.runs[first + i];
          rec = detail::run_of(j);
          rec.scenario = static_cast<int>(sc);
          rec.solver = i / cfg_.realizations;
          finished[i] = 1;
          if (journal_) journal_->add_run_json(j);  // run_json of this very record
          bar.tick();
        },
        interrupted);
    const bool stop = detail::broadcast(nlohmann::json(interrupted())).get<bool>();
    if (stop || interrupted()) out_.interrupted = true;
  }

  // The lower bound of each realization (one per realization, shared by the solvers), and the
  // check that no run beat it: a run below its bound means the bound is wrong, never the run.
  void bound_runs(size_t sc, size_t first) {
    const auto& world = *scenes_[sc].world;
    std::vector<double> lb(cfg_.realizations);
    const WakeShadows shadows(world);
    for (int r = 0; r < cfg_.realizations; ++r)
      lb[r] = mission_lower_bound(world, env::make_realization(world.params, world.city, r),
                                  &shadows).time_s;
    for (size_t i = first; i < out_.runs.size(); ++i) {
      auto& rec = out_.runs[i];
      rec.lower_bound_s = lb[rec.realization];
      if (rec.success() && rec.metrics.mission_time_s < rec.lower_bound_s * (1 - 1e-12))
        std::fprintf(stderr,
                     "tdctm: warning: %s, %s, realization %d: mission time %.17g s is below "
                     "the lower bound %.17g s (a bug in harness/bound.cpp; please report)\n",
                     cfg_.scenario_labels[sc].c_str(), cfg_.solvers[rec.solver].label().c_str(),
                     rec.realization, rec.metrics.mission_time_s, rec.lower_bound_s);
    }
  }

  // After an interrupt: runs of later scenarios that the journal holds count as finished too.
  void count_finished(size_t processed) {
    out_.finished_runs = out_.runs.size();
    if (journal_)
      for (const auto& [key, r] : journal_->runs()) {
        const auto& h = std::get<0>(key);
        bool seen = false;
        for (size_t sc = 0; sc < processed; ++sc) seen = seen || out_.scenario_hashes[sc] == h;
        if (!seen) ++out_.finished_runs;
      }
    out_.summary.clear();
  }

  const CompareConfig& cfg_;
  const int nsol_;
  const size_t nsc_;
  CompareResult out_;
  int my_rank_ = 0;
  bool lead_ = true, progress_ = false;
  std::vector<scenario::Params> params_;
  std::unique_ptr<detail::Journal> journal_;
  std::vector<Scene> scenes_;
  std::vector<int> prep_units_;  // sc * nsol + so
};

}  // namespace

CompareResult run_compare(const CompareConfig& cfg) { return Comparison(cfg).run(); }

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
  // What the solvers of each scenario were told (docs/model.md section 10), when any was not
  // told the truth: every row of a scenario planned on that belief and was scored in the truth.
  bool any_belief = false;
  for (const auto& h : r.belief_hashes) any_belief = any_belief || h != "truth";
  if (any_belief) {
    s += "\n| scenario | what the solvers were told (belief) | belief hash |\n| --- | --- | --- |\n";
    for (size_t sc = 0; sc < cfg.scenarios.size() && sc < r.belief_labels.size(); ++sc)
      s += "| " + cfg.scenario_labels[sc] + " | " + r.belief_labels[sc] + " | " +
           r.belief_hashes[sc] + " |\n";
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
  // Why runs failed: the first failure of each row that has one (its whole text is in
  // runs.csv, on one line, and in results.sqlite).
  std::string failures;
  for (const auto& row : r.summary) {
    if (row.successes == row.runs) continue;
    for (const auto& x : r.runs) {
      if (x.scenario != row.scenario || x.solver != row.solver || x.success()) continue;
      std::string why = x.status == "failed"
                            ? x.error
                            : "not every GT served within N_max steps (" +
                                  std::to_string(x.metrics.served) + " of " +
                                  std::to_string(cfg.scenarios[row.scenario].gts.count) + ")";
      std::string line;
      for (char c : why) line += c == '\n' ? ' ' : c == '|' ? '/' : c;
      if (line.size() > 300) line = line.substr(0, 297) + "...";
      std::snprintf(buf, sizeof buf, "| %s | %s | %d of %d | realization %d: ",
                    r.solvers[row.scenario][row.solver].spec.label().c_str(),
                    cfg.scenario_labels[row.scenario].c_str(), row.runs - row.successes, row.runs,
                    x.realization);
      failures += buf + line + " |\n";
      break;
    }
  }
  if (!failures.empty())
    s += "\n| solver | where | failed runs | first failure |\n| --- | --- | --- | --- |\n" + failures;
  return s;
}

}  // namespace tdctm::harness
