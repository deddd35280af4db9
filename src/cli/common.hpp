// Shared pieces of the tdctm subcommands: scenario options, errors, JSON printing.
#pragma once
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "tdctm/scenario/load.hpp"

namespace tdctm::cli {

// A usage error: printed as one line, exit code 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A command stopped by Ctrl-C or SIGTERM after saving what it had (a checkpoint, a journal):
// the message goes to stderr, the exit code is 128 + the signal (130 for Ctrl-C).
class Interrupted : public std::runtime_error {
 public:
  Interrupted(const std::string& what, int code) : std::runtime_error(what), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

struct ScenarioArgs {
  std::string file, preset, fading;
  std::string K;  // one value, or a comma list where a command sweeps
  std::string seed, city_seed, gt_seed, realizations;
  CLI::Option *o_preset = nullptr, *o_fading = nullptr, *o_K = nullptr, *o_seed = nullptr,
              *o_city = nullptr, *o_gt = nullptr, *o_real = nullptr;
};

void add_scenario_options(CLI::App* app, ScenarioArgs& a, bool k_list = false);
// Overrides from the flags given; K only when it is a single value.
scenario::Overrides overrides_of(const ScenarioArgs& a);
// The list of K values of --K (empty when not given).
std::vector<int> k_values(const ScenarioArgs& a);
// --seeds 1,2,3: training seeds (each in [0, 2^62]); throws UsageError naming the bad item.
std::vector<long> seed_list(const std::string& text);
// The scenario the flags describe (for --K lists: with the first value).
scenario::Params load(const ScenarioArgs& a);

long long parse_int(const std::string& flag, const std::string& v, long long lo, long long hi);
double parse_real(const std::string& flag, const std::string& v);

// Writes JSON to stdout; doubles at full round-trip precision.
void print_json(const nlohmann::json& j);

void register_city(CLI::App& app);
void register_inspect(CLI::App& app);
void register_rollout(CLI::App& app);
void register_compare(CLI::App& app, const std::string& command_line);
void register_solvers(CLI::App& app);
void register_train(CLI::App& app, const std::string& command_line);
void register_report(CLI::App& app);
void register_cetsp(CLI::App& app);

// Draws a compare folder's figures (scripts/plot.py) and its HTML report (scripts/report.py);
// false with the reason in *why when a script fails (no matplotlib or plotly, say).
bool draw_figures(const std::string& dir, std::string* why);

}  // namespace tdctm::cli
