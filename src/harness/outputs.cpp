// The files of a comparison. Every file is written to a temporary name in the same folder and
// renamed, so a reader never sees a half-written file.
#include <sqlite3.h>

#include <Eigen/Core>
#include <boost/version.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "csv_cells.hpp"
#include "tdctm/city/city.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/util/atomic_file.hpp"
#include "tdctm/version_info.hpp"

namespace tdctm::harness {

namespace fs = std::filesystem;

namespace {

void write_atomic(const fs::path& path, const std::string& content) {
  util::write_file_atomic(path.string(), content);
}

// A multi-line text (a traceback, a solver's message) as one line: its lines joined by " | ".
// The full text stays in results.sqlite and meta.json.
std::string one_line(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\r') continue;
    if (s[i] == '\n') {
      if (i + 1 < s.size()) out += " | ";
    } else {
      out += s[i];
    }
  }
  return out;
}

using cells::csv_field;
using cells::num;

std::string safe_name(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.' && c != '+')
      c = '_';
  return s;
}

// What scenario sc's solvers were told, and its hash ("truth" for both by default).
std::string belief_of(const CompareResult& r, size_t sc) {
  return sc < r.belief_labels.size() ? r.belief_labels[sc] : "truth";
}
std::string belief_hash_of(const CompareResult& r, size_t sc) {
  return sc < r.belief_hashes.size() ? r.belief_hashes[sc] : "truth";
}

std::string runs_csv(const CompareConfig& cfg, const CompareResult& r) {
  std::ostringstream os;
  os << "scenario,scenario_hash,K,solver,realization,start_x,start_y,start_z,fading_seed,status,"
        "error,success,mission_time_s,steps,flight_distance_m,hover_time_s,served,gts,"
        "violations,energy_j,lower_bound_s,ratio_to_bound,prepare_s,plan_s,act_s,decision_us,rank,"
        "belief,belief_hash,train_seed\n";
  for (const auto& x : r.runs) {
    const auto& sr = r.solvers[x.scenario][x.solver];
    const auto& p = cfg.scenarios[x.scenario];
    os << csv_field(cfg.scenario_labels[x.scenario]) << ',' << r.scenario_hashes[x.scenario] << ','
       << p.gts.count << ',' << csv_field(sr.spec.label()) << ',' << x.realization << ','
       << num(x.start.x) << ',' << num(x.start.y) << ',' << num(x.start.z) << ',' << x.fading_seed
       << ',' << x.status << ',' << csv_field(one_line(x.error)) << ',' << (x.success() ? 1 : 0) << ','
       << num(x.metrics.mission_time_s) << ',' << x.metrics.steps << ','
       << num(x.metrics.flight_distance_m) << ',' << num(x.metrics.hover_time_s) << ','
       << x.metrics.served << ',' << p.gts.count << ',' << x.metrics.violations << ','
       << num(x.metrics.energy_j) << ',' << num(x.lower_bound_s) << ',' << num(x.ratio_to_bound()) << ',' << num(sr.summary.wall_s) << ',' << num(x.plan_s) << ',' << num(x.act_s) << ','
       << num(x.decision_us) << ',' << x.rank << ',' << csv_field(belief_of(r, x.scenario)) << ','
       << belief_hash_of(r, x.scenario) << ',';
    // The training seed of a learner's run; empty for a solver that does not train.
    if (const long seed = train_seed(sr); seed >= 0) os << seed;
    os << '\n';
  }
  return os.str();
}

std::string summary_csv(const CompareConfig& cfg, const CompareResult& r) {
  std::ostringstream os;
  os << "scenario,scenario_hash,K,solver,status,runs,successes,success_rate,success_ci_lo,"
        "success_ci_hi,mission_time_mean_s,mission_time_ci_lo_s,mission_time_ci_hi_s,"
        "mission_time_median_s,mission_time_q1_s,mission_time_q3_s,flight_distance_mean_m,"
        "hover_time_mean_s,steps_mean,violations_mean,energy_mean_j,lower_bound_mean_s,ratio_to_bound_mean,"
        "prepare_s,plan_s_mean,decision_us_mean,uses_city_map,decided_by,belief,belief_hash\n";
  for (const auto& s : r.summary) {
    const auto& sr = r.solvers[s.scenario][s.solver];
    os << csv_field(cfg.scenario_labels[s.scenario]) << ',' << r.scenario_hashes[s.scenario] << ','
       << cfg.scenarios[s.scenario].gts.count << ',' << csv_field(sr.spec.label()) << ','
       << to_string(sr.summary.status) << ',' << s.runs << ',' << s.successes << ','
       << num(s.success_rate) << ',' << num(s.success_lo) << ',' << num(s.success_hi) << ','
       << num(s.time_mean) << ',' << num(s.time_lo) << ',' << num(s.time_hi) << ','
       << num(s.time_median) << ',' << num(s.time_q1) << ',' << num(s.time_q3) << ','
       << num(s.distance_mean) << ',' << num(s.hover_mean) << ',' << num(s.steps_mean) << ','
       << num(s.violations_mean) << ',' << num(s.energy_mean) << ',' << num(s.bound_mean) << ',' << num(s.ratio_mean) << ','
       << num(s.prepare_s) << ',' << num(s.plan_s_mean) << ','
       << num(s.decision_us_mean) << ',' << (sr.caps.uses_city_map ? 1 : 0) << ','
       << csv_field(sr.summary.decided_by) << ',' << csv_field(belief_of(r, s.scenario)) << ','
       << belief_hash_of(r, s.scenario) << '\n';
  }
  return os.str();
}

// SQLite, in the spirit of OMPL's benchmark database: experiments, scenarios, solver
// configurations, preparations, runs and progress curves.
class Db {
 public:
  explicit Db(const std::string& path) {
    if (sqlite3_open(path.c_str(), &db_) != SQLITE_OK)
      throw std::runtime_error("cannot create " + path + ": " + sqlite3_errmsg(db_));
  }
  ~Db() { sqlite3_close(db_); }
  void exec(const std::string& sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      std::string m = err ? err : "?";
      sqlite3_free(err);
      throw std::runtime_error("sqlite: " + m + " in: " + sql.substr(0, 80));
    }
  }
  // Inserts one row; values are bound as text, integers or doubles.
  using Value = std::variant<std::nullptr_t, long long, double, std::string>;
  void insert(const std::string& table, const std::vector<Value>& vals) {
    std::string sql = "INSERT INTO " + table + " VALUES (";
    for (size_t i = 0; i < vals.size(); ++i) sql += i ? ",?" : "?";
    sql += ")";
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &st, nullptr) != SQLITE_OK)
      throw std::runtime_error(std::string("sqlite: ") + sqlite3_errmsg(db_));
    for (size_t i = 0; i < vals.size(); ++i) {
      const int c = static_cast<int>(i + 1);
      std::visit(
          [&](const auto& v) {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, std::nullptr_t>) sqlite3_bind_null(st, c);
            else if constexpr (std::is_same_v<T, long long>) sqlite3_bind_int64(st, c, v);
            else if constexpr (std::is_same_v<T, double>) {
              if (std::isfinite(v)) sqlite3_bind_double(st, c, v);
              else sqlite3_bind_null(st, c);
            } else sqlite3_bind_text(st, c, v.c_str(), -1, SQLITE_TRANSIENT);
          },
          vals[i]);
    }
    const int rc = sqlite3_step(st);
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE) throw std::runtime_error(std::string("sqlite: ") + sqlite3_errmsg(db_));
  }

 private:
  sqlite3* db_ = nullptr;
};

void write_sqlite(const fs::path& path, const CompareConfig& cfg, const CompareResult& r,
                  const nlohmann::json& meta) {
  const fs::path tmp = path.parent_path() / ("." + path.filename().string() + ".tmp");
  fs::remove(tmp);
  {
    Db db(tmp.string());
    db.exec("PRAGMA journal_mode=OFF; PRAGMA synchronous=OFF; BEGIN;");
    db.exec("CREATE TABLE experiments (id INTEGER PRIMARY KEY, version TEXT, git_commit TEXT, "
            "command TEXT, started TEXT, finished TEXT, threads INTEGER, realizations INTEGER, "
            "meta_json TEXT)");
    db.exec("CREATE TABLE scenarios (id INTEGER PRIMARY KEY, label TEXT, hash TEXT, world_hash "
            "TEXT, K INTEGER, params_json TEXT, belief TEXT, belief_hash TEXT)");
    db.exec("CREATE TABLE solvers (id INTEGER PRIMARY KEY, name TEXT, label TEXT, "
            "options_json TEXT, needs_training INTEGER, stochastic INTEGER, uses_city_map "
            "INTEGER, handles_tall_buildings INTEGER)");
    db.exec("CREATE TABLE preparations (scenario_id INTEGER, solver_id INTEGER, status TEXT, "
            "message TEXT, wall_s REAL, iterations INTEGER, progress_label TEXT, extra_json TEXT, "
            "decided_by TEXT, options_json TEXT, uses_city_map INTEGER)");
    db.exec("CREATE TABLE runs (scenario_id INTEGER, solver_id INTEGER, realization INTEGER, "
            "start_x REAL, start_y REAL, start_z REAL, fading_seed TEXT, status TEXT, error TEXT, "
            "success INTEGER, mission_time_s REAL, steps INTEGER, flight_distance_m REAL, "
            "hover_time_s REAL, served INTEGER, violations INTEGER, plan_s REAL, act_s REAL, "
            "decision_us REAL, lower_bound_s REAL, ratio_to_bound REAL, energy_j REAL)");
    db.exec("CREATE TABLE progress (scenario_id INTEGER, solver_id INTEGER, time_s REAL, "
            "iteration INTEGER, value REAL, label TEXT)");
    db.insert("experiments", {1LL, std::string(TDCTM_VERSION), std::string(TDCTM_COMMIT),
                              cfg.command_line, r.started, r.finished,
                              static_cast<long long>(r.threads),
                              static_cast<long long>(cfg.realizations), meta.dump()});
    for (size_t sc = 0; sc < cfg.scenarios.size(); ++sc)
      db.insert("scenarios", {static_cast<long long>(sc), cfg.scenario_labels[sc],
                              r.scenario_hashes[sc], r.world_hashes[sc],
                              static_cast<long long>(cfg.scenarios[sc].gts.count),
                              scenario::to_json(cfg.scenarios[sc]).dump(), belief_of(r, sc),
                              belief_hash_of(r, sc)});
    for (size_t so = 0; so < cfg.solvers.size(); ++so) {
      const auto& s = r.solvers.at(0).at(so);
      db.insert("solvers", {static_cast<long long>(so), s.spec.name, s.spec.label(),
                            s.options.dump(), (long long)s.caps.needs_training,
                            (long long)s.caps.stochastic, (long long)s.caps.uses_city_map,
                            (long long)s.caps.handles_tall_buildings});
    }
    for (size_t sc = 0; sc < r.solvers.size(); ++sc)
      for (size_t so = 0; so < r.solvers[sc].size(); ++so) {
        const auto& rec = r.solvers[sc][so];
        const auto& s = rec.summary;
        db.insert("preparations", {(long long)sc, (long long)so, std::string(to_string(s.status)),
                                   s.message, s.wall_s, (long long)s.iterations, s.progress_label,
                                   s.extra.dump(), s.decided_by, rec.options.dump(),
                                   (long long)rec.caps.uses_city_map});
        for (const auto& pt : s.progress)
          db.insert("progress", {(long long)sc, (long long)so, pt.time_s, (long long)pt.iteration,
                                 pt.value, s.progress_label});
      }
    for (const auto& x : r.runs)
      db.insert("runs", {(long long)x.scenario, (long long)x.solver, (long long)x.realization,
                         x.start.x, x.start.y, x.start.z, std::to_string(x.fading_seed), x.status,
                         x.error, (long long)x.success(), x.metrics.mission_time_s,
                         (long long)x.metrics.steps, x.metrics.flight_distance_m,
                         x.metrics.hover_time_s, (long long)x.metrics.served,
                         (long long)x.metrics.violations, x.plan_s, x.act_s, x.decision_us,
                         x.lower_bound_s, x.ratio_to_bound(), x.metrics.energy_j});
    db.exec("COMMIT;");
  }
  fs::rename(tmp, path);
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      const auto c = line.find(':');
      return c == std::string::npos ? line : line.substr(c + 2);
    }
  return "unknown";
}

}  // namespace

nlohmann::json provenance() {
  nlohmann::json j;
  j["tdctm_version"] = TDCTM_VERSION;
  j["git_commit"] = TDCTM_COMMIT;
  j["compiler"] = TDCTM_CXX_COMPILER;
  j["cpu"] = cpu_model();
  j["hardware_threads"] = std::thread::hardware_concurrency();
  auto& lib = j["libraries"];
  lib["eigen"] = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) +
                 "." + std::to_string(EIGEN_MINOR_VERSION);
  lib["boost"] = BOOST_LIB_VERSION;
  lib["sqlite"] = sqlite3_libversion();
  const nlohmann::json more = solver_library_versions();
  for (const auto& [k, v] : more.items()) lib[k] = v;
  return j;
}

void write_outputs(const CompareConfig& cfg, const CompareResult& r) {
  if (cfg.out_dir.empty()) return;
  if (r.interrupted)
    throw std::logic_error("write_outputs: the comparison was interrupted; its journal holds the "
                           "finished runs");
  const fs::path dir(cfg.out_dir);
  fs::create_directories(dir);
  nlohmann::json meta = provenance();
  // Under MPI every rank saw the same command; the launcher is named too.
  meta["command"] = r.mpi_ranks > 1 ? "mpirun -n " + std::to_string(r.mpi_ranks) + " " + cfg.command_line
                                    : cfg.command_line;
  meta["started"] = r.started;
  meta["finished"] = r.finished;
  meta["threads"] = r.threads;    // worker threads per rank
  meta["mpi_ranks"] = r.mpi_ranks;  // processes (mpirun -n N); which rank did what: runs.csv "rank", solvers[].rank
  meta["realizations"] = cfg.realizations;
  meta["resumed_runs"] = r.reused_runs;  // taken from the journal of an interrupted run
  auto& scs = meta["scenarios"] = nlohmann::json::array();
  for (size_t sc = 0; sc < cfg.scenarios.size(); ++sc) {
    nlohmann::json s;
    s["label"] = cfg.scenario_labels[sc];
    s["scenario_hash"] = r.scenario_hashes[sc];
    s["world_hash"] = r.world_hashes[sc];
    // What the solvers were told (docs/model.md section 10) and the world they planned in.
    s["belief"] = belief_of(r, sc);
    s["belief_hash"] = belief_hash_of(r, sc);
    if (sc < r.belief_world_hashes.size()) s["belief_world_hash"] = r.belief_world_hashes[sc];
    s["params"] = scenario::to_json(cfg.scenarios[sc]);
    auto& sol = s["solvers"] = nlohmann::json::array();
    for (const auto& x : r.solvers[sc])
      sol.push_back({{"label", x.spec.label()}, {"name", x.spec.name}, {"options", x.options},
                     {"status", to_string(x.summary.status)}, {"message", x.summary.message},
                     {"decided_by", x.summary.decided_by},
                     {"uses_city_map", x.caps.uses_city_map},
                     {"prepare_s", x.summary.wall_s}, {"iterations", x.summary.iterations},
                     {"extra", x.summary.extra}, {"rank", x.rank},
                     {"train_seed", train_seed(x) >= 0 ? nlohmann::json(train_seed(x)) : nlohmann::json()}});
    scs.push_back(s);
  }
  write_atomic(dir / "runs.csv", runs_csv(cfg, r));
  write_atomic(dir / "summary.csv", summary_csv(cfg, r));
  write_atomic(dir / "seeds.csv", seeds_csv(cfg, r));
  std::string md = "# tdctm compare\n\n`" + cfg.command_line + "`\n\n";
  md += "tdctm " + std::string(TDCTM_VERSION) + ", commit " + TDCTM_COMMIT + "; scenarios: ";
  for (size_t sc = 0; sc < cfg.scenarios.size(); ++sc)
    md += (sc ? ", " : "") + cfg.scenario_labels[sc] + " (" + r.scenario_hashes[sc] + ")";
  md += "; " + std::to_string(cfg.realizations) + " realizations each.\n\n" +
        summary_markdown(cfg, r) +
        "\nSuccess: every GT served within N_max steps; failures and errors count as failures. "
        "Mission time, distance, hover, steps and violations: over successful runs.\n";
  // A learner flown with several training seeds: the table over seeds (seeds.csv has it always).
  bool several = false;
  for (const auto& row : seed_table(cfg, r)) several = several || row.members.size() > 1;
  if (several)
    md += "\n## Over training seeds\n\n" + seeds_markdown(cfg, r) +
          "\nEvery run of every seed: a failed run ranks behind every success (time +inf), so the "
          "interquartile mean (IQM) is finite while at most a quarter of the runs fail (else -). "
          "The 95 % interval is a two-level bootstrap (2000 resamples of the realizations, and "
          "of the seeds within each); P(better than X) is, per realization, the share of pairs of "
          "runs, one of each row, in which this row's is faster (a tie one half), averaged over "
          "the realizations.\n";
  write_atomic(dir / "summary.md", md);
  if (cfg.write_trajectories) {
    fs::create_directories(dir / "trajectories");
    // Each scenario's city beside its paths (as `tdctm city --json` writes it), so that a
    // figure or the report draws the world the runs flew in.
    for (size_t sc = 0; sc < cfg.scenarios.size(); ++sc) {
      nlohmann::json j = city::City(cfg.scenarios[sc]).to_json();
      j["scenario"] = cfg.scenario_labels[sc];
      j["scenario_hash"] = r.scenario_hashes[sc];
      write_atomic(dir / "trajectories" / (safe_name(cfg.scenario_labels[sc]) + ".city.json"),
                   j.dump() + "\n");
    }
    for (size_t sc = 0; sc < cfg.scenarios.size(); ++sc)
      for (size_t so = 0; so < cfg.solvers.size(); ++so) {
        std::ostringstream os;
        // woken: the GTs served in the step, by index, separated by spaces (empty if none).
        os << "realization,step,x,y,z,served,hover_s,time_s,energy_j,woken\n";
        for (const auto& x : r.runs) {
          if (x.scenario != static_cast<int>(sc) || x.solver != static_cast<int>(so)) continue;
          for (const auto& t : x.trajectory) {
            os << x.realization << ',' << t.n << ',' << num(t.position.x) << ','
               << num(t.position.y) << ',' << num(t.position.z) << ',' << t.served << ','
               << num(t.hover_s) << ',' << num(t.time_s) << ',' << num(t.energy_j) << ',';
            for (size_t i = 0; i < t.woken.size(); ++i) os << (i ? " " : "") << t.woken[i];
            os << '\n';
          }
        }
        const std::string name = safe_name(cfg.scenario_labels[sc]) + "__" +
                                 safe_name(r.solvers[sc][so].spec.label()) + ".csv";
        write_atomic(dir / "trajectories" / name, os.str());
      }
  }
  write_sqlite(dir / "results.sqlite", cfg, r, meta);
  write_atomic(dir / "meta.json", meta.dump(2) + "\n");
  // Every final file is in place: the journal of the runs is no longer needed.
  std::error_code ec;
  fs::remove_all(fs::path(journal_path(cfg.out_dir)).parent_path(), ec);
}

}  // namespace tdctm::harness
