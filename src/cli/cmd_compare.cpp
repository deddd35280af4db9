// tdctm compare: the main job.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <toml.hpp>

#include "common.hpp"
#include "tdctm/env/belief.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/harness/mpi.hpp"

namespace tdctm::cli {

namespace {

struct CompareArgs {
  ScenarioArgs s;
  std::string solvers = "scan,aco";
  std::string sweep;
  std::string seeds;  // training seeds of the learning solvers
  int jobs = 0;
  std::string out = "out/compare";
  double budget_s = 0;
  bool no_trajectories = false, no_figures = false, quiet = false, resume = false;
};

// Short names for sweeps, besides the dotted keys of docs/model.md section 9.
std::string sweep_key(const std::string& k) {
  static const std::map<std::string, std::string> alias = {
      {"K", "gts.count"},           {"N_t", "channel.antennas"},
      {"alpha", "city.built_fraction"}, {"beta", "city.buildings_per_km2"},
      {"lambda", "city.height_scale_m"}, {"P", "channel.tx_power_dbm"},
      {"v_max", "uav.max_speed_mps"},   {"z_min", "uav.z_min_m"},
      {"z_max", "uav.z_max_m"},         {"D", "city.area_m"}};
  auto it = alias.find(k);
  return it == alias.end() ? k : it->second;
}

// [solvers.NAME] tables of the scenario file: options as key=value text, before the flags'.
std::vector<std::pair<std::string, std::string>> file_options(const std::string& file,
                                                              const std::string& solver) {
  std::vector<std::pair<std::string, std::string>> out;
  if (file.empty()) return out;
  const auto root = toml::parse(file);  // already validated by load()
  if (!root.contains("solvers")) return out;
  const auto& t = toml::find(root, "solvers");
  if (!t.is_table())
    throw UsageError(file + ": solvers must be a table of [solvers.NAME] tables");
  if (!t.contains(solver)) return out;
  const auto& st = toml::find(t, solver);
  if (!st.is_table()) throw UsageError(file + ": solvers." + solver + " must be a table");
  for (const auto& [k, v] : st.as_table()) {
    std::string text;
    if (v.is_string()) text = v.as_string().str;
    else if (v.is_boolean()) text = v.as_boolean() ? "true" : "false";
    else if (v.is_integer()) text = std::to_string(v.as_integer());
    else if (v.is_floating()) {
      std::ostringstream os;
      os.precision(17);
      os << v.as_floating();
      text = os.str();
    } else {
      throw UsageError(file + ": solvers." + solver + "." + k + " must be a number, a boolean "
                       "or a string");
    }
    out.emplace_back(k, text);
  }
  return out;
}

void run_compare_cmd(const CompareArgs& a, const std::string& command_line) {
  harness::CompareConfig cfg;
  cfg.command_line = command_line;
  const auto base = load(a.s);
  cfg.realizations = base.mission.realizations;
  cfg.jobs = a.jobs;
  if (a.jobs < 0) throw UsageError("--jobs = " + std::to_string(a.jobs) + ": must be >= 0");
  cfg.out_dir = a.out;
  cfg.progress = !a.quiet;
  cfg.write_trajectories = !a.no_trajectories;
  if (a.budget_s < 0) throw UsageError("--budget must be >= 0 (seconds; 0 = no limit)");
  if (a.budget_s > 0) cfg.prepare_time_s = a.budget_s;
  // Solvers: unknown names and bad options are refused before anything runs.
  try {
    cfg.solvers = harness::parse_solver_list(a.solvers);
    for (auto& spec : cfg.solvers) {
      auto opts = file_options(a.s.file, spec.name);
      opts.insert(opts.end(), spec.options.begin(), spec.options.end());
      spec.options = opts;
      harness::registry().create(spec);
    }
    if (!a.seeds.empty()) cfg.solvers = harness::expand_seeds(cfg.solvers, seed_list(a.seeds));
  } catch (const harness::OptionError& e) {
    throw UsageError(e.what());
  }
  // Scenarios: the K list times the sweep values.
  auto ks = k_values(a.s);
  std::vector<std::pair<std::string, std::string>> sweep_vals;  // (label, value)
  std::string skey;
  if (!a.sweep.empty()) {
    const auto eq = a.sweep.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == a.sweep.size())
      throw UsageError("--sweep = \"" + a.sweep + "\": write KEY=v1,v2,... (for example N_t=4,8,12)");
    skey = a.sweep.substr(0, eq);
    std::stringstream ss(a.sweep.substr(eq + 1));
    std::string v;
    while (std::getline(ss, v, ',')) sweep_vals.emplace_back(skey + "=" + v, v);
  }
  const bool has_k = !ks.empty();
  if (!has_k) ks.push_back(base.gts.count);
  if (sweep_vals.empty()) sweep_vals.emplace_back("", "");
  for (int k : ks)
    for (const auto& [label, v] : sweep_vals) {
      auto p = base;
      p.gts.count = k;
      std::string name = has_k || label.empty() ? "K=" + std::to_string(k) : "";
      if (!label.empty()) {
        scenario::set_by_name(p, sweep_key(skey), v);
        name += (name.empty() ? "" : ",") + label;
      }
      scenario::validate(p);
      cfg.scenarios.push_back(p);
      cfg.scenario_labels.push_back(name);
    }
  // Each solver checks what it would load against each scenario, before any work.
  for (const auto& p : cfg.scenarios) {
    // In the world the solvers are told (docs/model.md section 10), as they will prepare.
    const env::World truth(p);
    const auto told = env::believed_world(truth);
    const env::World& w = told ? *told : truth;
    for (const auto& spec : cfg.solvers)
      if (auto err = harness::registry().create(spec)->preflight(w); !err.empty())
        throw UsageError("solver " + spec.label() + ": " + err);
  }
  // The output folder must be writable before any work starts.
  if (!cfg.out_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(cfg.out_dir, ec);
    // (One probe per MPI rank: the ranks share the folder.)
    const auto probe = std::filesystem::path(cfg.out_dir) /
                       (".tdctm_write_probe." + std::to_string(harness::mpi::rank()));
    std::ofstream t(probe);
    if (ec || !t)
      throw UsageError("--out " + cfg.out_dir + ": cannot create or write this folder");
    t.close();
    std::filesystem::remove(probe, ec);
  }
  cfg.resume = a.resume;
  if (a.resume && cfg.out_dir.empty())
    throw UsageError("--resume: give the --out folder of the interrupted comparison");
  harness::install_interrupt_handler();
  harness::CompareResult res;
  try {
    res = harness::run_compare(cfg);
  } catch (const harness::ResumeError& e) {
    throw UsageError(e.what());
  }
  if (res.interrupted)
    throw Interrupted(std::to_string(res.finished_runs) + " of " +
                          std::to_string(res.total_runs) + " runs finished" +
                          (cfg.out_dir.empty()
                               ? std::string(" (no --out folder: nothing kept)")
                               : " and kept in " + harness::journal_path(cfg.out_dir) +
                                     "; the same command with --resume continues"),
                      harness::interrupt_exit_code());
  if (harness::mpi::rank() != 0) return;  // rank 0 gathered every result and writes them
  harness::write_outputs(cfg, res);
  std::cout << harness::summary_markdown(cfg, res);
  if (cfg.out_dir.empty()) return;
  std::cerr << "wrote " << cfg.out_dir << "/{runs.csv,summary.csv,summary.md,"
            << (cfg.write_trajectories ? "trajectories/," : "") << "results.sqlite,meta.json}\n";
  if (a.no_figures) return;
  // The results are written: a figure that cannot be drawn is said, and loses nothing.
  if (std::string why; draw_figures(cfg.out_dir, &why))
    std::cerr << "wrote " << cfg.out_dir << "/fig_*.{png,svg} and " << cfg.out_dir
              << "/report.html (3D trajectories; opens offline)\n";
  else
    std::cerr << "tdctm compare: figures not drawn (" << why << "); the results are complete; "
              << "`tdctm report " << cfg.out_dir << "` draws them, --no-figures skips them\n";
}

}  // namespace

void register_compare(CLI::App& app, const std::string& command_line) {
  auto a = std::make_shared<CompareArgs>();
  auto* sub = app.add_subcommand("compare", "Compare solvers on the same realizations");
  std::string listed;
  for (const auto& n : harness::registry().names())
    listed += "\n    " + n + std::string(n.size() < 11 ? 11 - n.size() : 1, ' ') +
              harness::registry().description(n);
  sub->add_option("--solvers", a->solvers,
                  "Comma list of solvers, each with options: aco:ants=64:iterations=500,scan "
                  "(default " + a->solvers + "; `tdctm solvers NAME` shows a solver's options):" +
                      listed)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  add_scenario_options(sub, a->s, true);
  sub->add_option("--sweep", a->sweep, "Sweep one parameter: N_t=4,8,12 or channel.antennas=4,8");
  sub->add_option("--seeds", a->seeds,
                  "Training seeds: each learning solver (ddpg, td3, sac) flies one actor per seed "
                  "as its own rows (runs.csv train_seed; seeds.csv and summary.md the table over "
                  "seeds), e.g. 1,2,3");
  sub->add_option("--jobs", a->jobs, "Threads (0 = every core); results do not depend on it");
  sub->add_option("--out", a->out, "Output folder (default out/compare)");
  sub->add_option("--budget", a->budget_s, "Wall-clock budget per solver preparation, s (0 = none)");
  sub->add_flag("--no-trajectories", a->no_trajectories, "Skip trajectories/ (and the 3D views)");
  sub->add_flag("--no-figures", a->no_figures,
                "Skip the figures (fig_*.png, .svg) and report.html, which `tdctm report DIR` "
                "draws later");
  sub->add_flag("--quiet", a->quiet, "No progress on stderr");
  sub->add_flag("--resume", a->resume,
                "Continue an interrupted comparison in --out (same arguments): finished runs "
                "are taken from OUT/.partial/runs.jsonl");
  sub->callback([a, command_line] { run_compare_cmd(*a, command_line); });
}

void register_solvers(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "solvers", "List the solvers, or show the options of the solvers named (tdctm solvers ddpg)");
  auto names = std::make_shared<std::vector<std::string>>();
  sub->add_option("names", *names, "Solvers to show in full (default: every solver, in full)");
  sub->callback([names] {
    const auto& r = harness::registry();
    for (const auto& n : *names)
      if (!r.has(n)) {
        std::string known;
        for (const auto& k : r.names()) known += (known.empty() ? "" : ", ") + k;
        throw UsageError("tdctm solvers: no solver \"" + n + "\"; known: " + known);
      }
    const auto shown = names->empty() ? r.names() : *names;
    for (const auto& n : shown) {
      auto s = r.create({n, {}});
      std::cout << n << ": " << r.description(n) << "\n" << s->options().help() << "\n";
    }
  });
}

}  // namespace tdctm::cli
