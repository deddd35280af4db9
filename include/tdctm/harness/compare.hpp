// tdctm compare: every solver meets the same realizations of every scenario; the runs are
// spread over threads with results independent of the thread count; tables, trajectories,
// an SQLite database and provenance are written to one folder.
#pragma once
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tdctm/harness/solver.hpp"
#include "tdctm/scenario/params.hpp"

namespace tdctm::harness {

struct CompareConfig {
  std::vector<scenario::Params> scenarios;
  std::vector<std::string> scenario_labels;  // "K=25", "N_t=8", or "default"
  std::vector<SolverSpec> solvers;
  int realizations = 25;
  int jobs = 0;                              // 0: every core
  double prepare_time_s = Budget::kNoTimeLimit;  // per solver and scenario
  std::string out_dir;                       // empty: write nothing
  std::string command_line;
  bool progress = true;                      // a progress bar on stderr
  bool write_trajectories = true;
  // Every finished run (and preparation) is appended to the journal out_dir/.partial/runs.jsonl
  // as it ends, one flushed JSON line each, so Ctrl-C, SIGKILL or a crash loses at most the
  // runs in flight. With resume, the journal must come from the same comparison (scenario
  // hashes, solver labels and resolved options, realizations; else ResumeError) and the runs
  // it holds are taken from it instead of being run again. Without resume an existing journal
  // is replaced. write_outputs removes it once the final files are in place.
  bool resume = false;
};

// --resume refused: no journal, a journal of another comparison, or a corrupted one.
class ResumeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Where the journal of a comparison writing into out_dir lives.
std::string journal_path(const std::string& out_dir);

struct RunRecord {
  int scenario = 0, solver = 0, realization = 0;
  Vec3 start;
  std::uint64_t fading_seed = 0;
  std::string status = "ok";  // ok | failed
  std::string error;
  env::Metrics metrics;
  double plan_s = 0;      // making this realization's policy
  double act_s = 0;       // the rollout (every decision and step)
  double decision_us = 0; // mean wall time of one decision
  int rank = 0;           // the MPI rank that ran it (0 without MPI)
  // The realization's mission-time lower bound (harness/bound.hpp; the same for every solver)
  // and mission_time_s / it for a successful run (else NaN).
  double lower_bound_s = std::numeric_limits<double>::quiet_NaN();
  double ratio_to_bound() const {
    return success() ? metrics.mission_time_s / lower_bound_s
                     : std::numeric_limits<double>::quiet_NaN();
  }
  std::vector<env::TrajectoryPoint> trajectory;
  bool success() const { return status == "ok" && metrics.success; }
};

struct SolverRecord {
  SolverSpec spec;
  nlohmann::json options;  // resolved, every option
  Capabilities caps;
  Summary summary;         // of the preparation
  int rank = 0;            // the MPI rank that prepared it (0 without MPI)
};

struct SummaryRow {
  int scenario = 0, solver = 0;
  int runs = 0, successes = 0;
  double success_rate = 0, success_lo = 0, success_hi = 0;
  double time_mean = 0, time_lo = 0, time_hi = 0, time_median = 0, time_q1 = 0, time_q3 = 0;
  double distance_mean = 0, hover_mean = 0, steps_mean = 0, violations_mean = 0;
  double energy_mean = 0;  // J, over successful runs
  double prepare_s = 0, plan_s_mean = 0, decision_us_mean = 0;
  // Mean lower bound over the scenario's realizations; mean ratio to it over successful runs.
  double bound_mean = 0, ratio_mean = 0;
};

struct CompareResult {
  std::vector<std::string> scenario_hashes, world_hashes;
  // What each scenario's solvers were told (docs/model.md section 10): scenario::belief_label
  // and belief_hash ("truth" for both when they were told the truth), and the believed
  // world's hash (the truth's world hash then).
  std::vector<std::string> belief_labels, belief_hashes, belief_world_hashes;
  std::vector<std::vector<SolverRecord>> solvers;  // [scenario][solver]
  std::vector<RunRecord> runs;                     // scenario-major, then solver, realization
  std::vector<SummaryRow> summary;
  std::string started, finished;                   // ISO 8601 UTC
  int threads = 1;  // worker threads per rank
  int mpi_ranks = 1;  // processes of the comparison (mpirun -n N)
  // Stopped by Ctrl-C or SIGTERM: runs holds only what was finished (see finished_runs), the
  // summary is empty, and the final files must not be written; the journal keeps the runs.
  bool interrupted = false;
  size_t finished_runs = 0;  // runs done, this process or the journal's
  size_t total_runs = 0;     // scenarios x solvers x realizations
  size_t reused_runs = 0;    // taken from the journal (resume)
};

// --seeds: every learning solver of `specs` (one that trains) once per training seed, with
// option seed=N (replacing any seed it was given); every other solver once, as given. Throws
// OptionError for an unknown solver or a bad option.
std::vector<SolverSpec> expand_seeds(const std::vector<SolverSpec>& specs, const std::vector<long>& seeds);

// The training seed of a solver record: its resolved `seed` option when it trains, else -1.
long train_seed(const SolverRecord& r);
// The solver's label without its seed option: the rows of one learner over its seeds share it.
std::string label_without_seed(const SolverSpec& s);

// One scenario and solver over its training seeds (every run of every seed), after Agarwal et
// al. (NeurIPS 2021). A failed run ranks behind every successful one (its time counts as +inf),
// so the interquartile mean is finite while at most a quarter of the runs (floor(n / 4)) fail,
// and a failure is the worse of any pair. The interval is a two-level bootstrap (realizations,
// then the seeds within each: stats.hpp); the probability of improvement compares the runs of
// each realization and averages over the realizations.
struct SeedRow {
  int scenario = 0;
  std::string solver;          // label_without_seed
  std::vector<int> members;    // solver indices, one per seed
  std::vector<long> seeds;     // -1 for a solver that does not train
  std::vector<double> seed_means;  // mean mission time of each seed's successful runs (NaN: none)
  std::vector<int> seed_successes;
  int runs = 0, successes = 0;
  double success_lo = 0, success_hi = 0;  // Wilson 95 %
  double iqm = 0, iqm_lo = 0, iqm_hi = 0;  // s; +inf when more than a quarter of the runs failed
                                           // (seeds.csv: empty; Markdown: -)
  double poi_aco = 0, poi_ompl = 0;        // P(a run beats one of aco / ompl); NaN: no such row
};
std::vector<SeedRow> seed_table(const CompareConfig& cfg, const CompareResult& r);
// seed_table as CSV (seeds.csv) and as a Markdown table.
std::string seeds_csv(const CompareConfig& cfg, const CompareResult& r);
std::string seeds_markdown(const CompareConfig& cfg, const CompareResult& r);

// Runs the comparison; throws ResumeError (before any work) when cfg.resume cannot be honoured.
CompareResult run_compare(const CompareConfig& cfg);

// The summary table as Markdown (what the terminal shows too).
std::string summary_markdown(const CompareConfig& cfg, const CompareResult& r);
// Writes runs.csv, summary.csv, summary.md, trajectories/, results.sqlite, meta.json into
// cfg.out_dir, each to a temporary name first and then renamed; then removes the journal.
void write_outputs(const CompareConfig& cfg, const CompareResult& r);

// Tools versions and machine facts for provenance (meta.json).
nlohmann::json provenance();

// Libraries of the solvers (OMPL, Ceres, Ipopt, NLopt): defined in the solvers library.
nlohmann::json solver_library_versions();

}  // namespace tdctm::harness
