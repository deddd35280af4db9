// Training seeds as an axis of a comparison: the expansion of a learner into one row per seed,
// and the table over seeds (interquartile mean, two-level bootstrap, probability of
// improvement; Agarwal et al., NeurIPS 2021).
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>

#include "csv_cells.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/harness/stats.hpp"

namespace tdctm::harness {

std::vector<SolverSpec> expand_seeds(const std::vector<SolverSpec>& specs, const std::vector<long>& seeds) {
  std::vector<SolverSpec> out;
  for (const auto& spec : specs) {
    if (seeds.empty() || !registry().create(spec)->capabilities().needs_training) {
      out.push_back(spec);
      continue;
    }
    for (const auto& [k, v] : spec.options)
      if (k == "checkpoint")
        throw OptionError("--seeds: solver " + spec.label() + " flies one given actor file (checkpoint=" +
                          v + "), one training; leave out checkpoint= or --seeds");
    for (long seed : seeds) {
      SolverSpec s = spec;
      std::erase_if(s.options, [](const auto& kv) { return kv.first == "seed"; });
      s.options.emplace_back("seed", std::to_string(seed));
      registry().create(s);  // the seed is in range
      out.push_back(std::move(s));
    }
  }
  return out;
}

long train_seed(const SolverRecord& r) {
  if (!r.caps.needs_training) return -1;
  // The seed that trained the actor flown (a file's header), else the option's.
  const auto& x = r.summary.extra;
  if (x.is_object() && x.contains("train_seed") && x["train_seed"].is_number_integer())
    return x["train_seed"].get<long>();
  if (!r.options.contains("seed") || !r.options["seed"].is_number_integer()) return -1;
  return r.options["seed"].get<long>();
}

std::string label_without_seed(const SolverSpec& s) {
  SolverSpec t = s;
  std::erase_if(t.options, [](const auto& kv) { return kv.first == "seed"; });
  return t.label();
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// The members' runs as mission times, a failure as +inf: out[realization][member].
std::vector<std::vector<double>> times_by_realization(const CompareResult& r, int scenario,
                                                      const std::vector<int>& members) {
  std::vector<std::vector<double>> out;
  for (const auto& x : r.runs) {
    if (x.scenario != scenario) continue;
    for (size_t m = 0; m < members.size(); ++m)
      if (x.solver == members[m]) {
        if (static_cast<size_t>(x.realization) >= out.size()) out.resize(x.realization + 1);
        out[x.realization].push_back(x.success() ? x.metrics.mission_time_s : kInf);
      }
  }
  return out;
}

std::vector<double> pooled(const std::vector<std::vector<double>>& v) {
  std::vector<double> out;
  for (const auto& s : v) out.insert(out.end(), s.begin(), s.end());
  return out;
}

// NaN and +inf (an IQM with a quarter or more of the runs failed) print as "-" and as an
// empty CSV cell, as every other table of compare does.
std::string fmt(double v, const char* f = "%.1f") {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

using cells::csv_field;
using cells::num;

}  // namespace

std::vector<SeedRow> seed_table(const CompareConfig& cfg, const CompareResult& r) {
  std::vector<SeedRow> rows;
  for (size_t sc = 0; sc < r.solvers.size(); ++sc) {
    // Rows of this scenario in the order their first seed appears.
    std::map<std::string, size_t> at;
    const size_t first = rows.size();
    for (size_t so = 0; so < r.solvers[sc].size(); ++so) {
      const auto& rec = r.solvers[sc][so];
      const std::string key = label_without_seed(rec.spec);
      auto it = at.find(key);
      if (it == at.end()) {
        it = at.emplace(key, rows.size()).first;
        SeedRow row;
        row.scenario = static_cast<int>(sc);
        row.solver = key;
        rows.push_back(row);
      }
      rows[it->second].members.push_back(static_cast<int>(so));
      rows[it->second].seeds.push_back(train_seed(rec));
    }
    // Each row's statistics, then its probability of improvement over the plain aco and ompl rows.
    std::vector<std::vector<std::vector<double>>> by(rows.size() - first);
    for (size_t i = first; i < rows.size(); ++i) {
      auto& row = rows[i];
      by[i - first] = times_by_realization(r, row.scenario, row.members);
      std::vector<int> ok(row.members.size(), 0);
      std::vector<double> sum(row.members.size(), 0.0);
      for (const auto& real : by[i - first])
        for (size_t m = 0; m < real.size() && m < ok.size(); ++m) {
          ++row.runs;
          if (std::isfinite(real[m])) ++ok[m], sum[m] += real[m];
        }
      for (size_t m = 0; m < ok.size(); ++m) {
        row.seed_successes.push_back(ok[m]);
        row.seed_means.push_back(ok[m] ? sum[m] / ok[m] : kNan);
        row.successes += ok[m];
      }
      const auto w = wilson(row.successes, row.runs);
      row.success_lo = w.lo;
      row.success_hi = w.hi;
      row.iqm = iqm(pooled(by[i - first]));
      const auto ci = two_level_bootstrap(by[i - first], iqm, 2000, 0.95, 1);
      row.iqm_lo = ci.lo;
      row.iqm_hi = ci.hi;
    }
    auto find = [&](const char* name) -> int {
      for (size_t i = first; i < rows.size(); ++i)
        if (rows[i].solver == name) return static_cast<int>(i - first);
      return -1;
    };
    const int aco = find("aco"), ompl = find("ompl");
    for (size_t i = first; i < rows.size(); ++i) {
      rows[i].poi_aco = aco < 0 ? kNan : probability_of_improvement_by_task(by[i - first], by[aco]);
      rows[i].poi_ompl = ompl < 0 ? kNan : probability_of_improvement_by_task(by[i - first], by[ompl]);
    }
  }
  (void)cfg;
  return rows;
}

std::string seeds_csv(const CompareConfig& cfg, const CompareResult& r) {
  std::ostringstream os;
  os << "scenario,K,solver,train_seeds,seeds,runs,successes,success_rate,success_ci_lo,success_ci_hi,"
        "iqm_mission_time_s,iqm_ci_lo_s,iqm_ci_hi_s,seed_mean_mission_time_s,seed_successes,"
        "poi_vs_aco,poi_vs_ompl\n";
  for (const auto& row : seed_table(cfg, r)) {
    std::string seeds, means, oks;
    for (size_t m = 0; m < row.members.size(); ++m) {
      // (Appended piece by piece: GCC 12 warns falsely of -Wrestrict on `" " + std::string`.)
      const char* sep = m ? " " : "";
      if (row.seeds[m] >= 0) seeds.append(sep).append(std::to_string(row.seeds[m]));
      means.append(sep).append(fmt(row.seed_means[m], "%.3f"));
      oks.append(sep).append(std::to_string(row.seed_successes[m]));
    }
    os << csv_field(cfg.scenario_labels[row.scenario]) << ',' << cfg.scenarios[row.scenario].gts.count
       << ',' << csv_field(row.solver) << ',' << seeds << ',' << row.members.size() << ',' << row.runs
       << ',' << row.successes << ',' << num(row.runs ? double(row.successes) / row.runs : kNan)
       << ',' << num(row.success_lo) << ',' << num(row.success_hi) << ',' << num(row.iqm) << ','
       << num(row.iqm_lo) << ',' << num(row.iqm_hi) << ',' << means << ',' << oks << ','
       << num(row.poi_aco) << ',' << num(row.poi_ompl) << '\n';
  }
  return os.str();
}

std::string seeds_markdown(const CompareConfig& cfg, const CompareResult& r) {
  std::string s =
      "| scenario | solver | seeds | success (95 % CI) | IQM mission time s [95 % CI] | "
      "per-seed mean s | P(better than aco) | P(better than ompl) |\n"
      "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  char buf[256];
  for (const auto& row : seed_table(cfg, r)) {
    std::string seeds, means;
    for (size_t m = 0; m < row.members.size(); ++m) {
      if (row.seeds[m] >= 0) seeds.append(seeds.empty() ? "" : " ").append(std::to_string(row.seeds[m]));
      means.append(m ? " / " : "").append(fmt(row.seed_means[m]));
    }
    std::snprintf(buf, sizeof buf, "%d/%d [%.2f, %.2f]", row.successes, row.runs, row.success_lo,
                  row.success_hi);
    s += "| " + cfg.scenario_labels[row.scenario] + " | " + row.solver + " | " +
         (seeds.empty() ? "-" : seeds) + " | " + buf + " | " + fmt(row.iqm) + " [" +
         fmt(row.iqm_lo) + ", " + fmt(row.iqm_hi) + "] | " + means + " | " +
         fmt(row.poi_aco, "%.2f") + " | " + fmt(row.poi_ompl, "%.2f") + " |\n";
  }
  return s;
}

}  // namespace tdctm::harness
