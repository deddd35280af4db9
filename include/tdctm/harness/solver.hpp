// One interface for learned and classical solvers (after OMPL's Planner and Ceres' Options /
// Summary). A solver is built with its options, prepares once per scenario under a budget
// (plans or trains), and then gives, for each realization, a policy that the environment
// rolls out. Options are plain structs, addressable by name through an OptionSet.
#pragma once
#include <algorithm>
#include <functional>
#include <initializer_list>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/budget.hpp"

namespace tdctm::harness {

enum class Status { kSolved, kApproximate, kTimeout, kInfeasible, kFailed };
const char* to_string(Status s);

struct ProgressPoint {
  double time_s = 0;
  long iteration = 0;
  double value = 0;  // best cost so far (planners) or episode return (learned solvers)
};

// What a preparation did (after Ceres' Solver::Summary).
struct Summary {
  Status status = Status::kSolved;
  std::string message;
  double wall_s = 0;
  long iterations = 0;
  std::string progress_label = "best_cost";  // what ProgressPoint::value means
  std::vector<ProgressPoint> progress;
  nlohmann::json extra = nlohmann::json::object();  // the solver's own figures
  // One line on what makes this solver's decisions, as prepared: a network alone, a network
  // reading a planner's output, a rule, a planner and how its legs were planned. Written into
  // summary.csv, summary.md, SQLite and meta.json beside the row, so that no reader takes a
  // row for what it is not. extra["flown_options"] (an object), when given, replaces the
  // row's recorded options (a solver that flies a file's own definition), and
  // extra["uses_city_map"] (a bool) its capability flag.
  std::string decided_by;
  std::string brief() const;
};

struct Capabilities {
  bool needs_training = false;
  bool stochastic = false;
  bool uses_city_map = false;
  bool handles_tall_buildings = false;  // plans around buildings that reach the flight band
};

class OptionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What an option changes, so that code can ask instead of keeping lists by hand: which
// options a stored trained model must match (algorithm and definition), which only change how
// a model is flown (flight), and which only run the work (run: files, progress, threads).
enum class OptionKind { kAlgorithm, kDefinition, kFlight, kRun };

// Binds option names to the fields of a solver's options struct, with ranges and help.
class OptionSet {
 public:
  explicit OptionSet(std::string solver) : solver_(std::move(solver)) {}
  void add(const std::string& key, int* v, int lo, int hi, const std::string& help);
  void add(const std::string& key, long* v, long lo, long hi, const std::string& help);
  void add(const std::string& key, double* v, double lo, double hi, const std::string& help);
  void add(const std::string& key, bool* v, const std::string& help);
  void add(const std::string& key, std::string* v, std::vector<std::string> allowed,
           const std::string& help);
  // A key this solver does not take on purpose: set() refuses it with `why` (e.g. which
  // solver has it) instead of the list of known keys.
  void refuse(const std::string& key, const std::string& why) { refused_[key] = why; }
  // Marks the given options (every one must exist) as of kind k; untagged ones are
  // kAlgorithm.
  void tag(std::initializer_list<const char*> keys, OptionKind k);
  OptionKind kind(const std::string& key) const;
  // Parses value into the field; throws OptionError naming the solver, key, value, allowed.
  // explicit_choice = false: a value filled in by the solver (a profile), not the user's.
  void set(const std::string& key, const std::string& value, bool explicit_choice = true);
  nlohmann::json to_json() const;
  std::string help() const;
  const std::string& solver() const { return solver_; }
  // Whether set() was called for key (an explicit choice, which a profile must not override).
  bool was_set(const std::string& key) const {
    return std::find(explicit_.begin(), explicit_.end(), key) != explicit_.end();
  }

 private:
  struct Entry {
    std::string key, help;
    std::variant<int*, long*, double*, bool*, std::string*> ptr;
    double lo = 0, hi = 0;
    std::vector<std::string> allowed;
    OptionKind kind = OptionKind::kAlgorithm;
  };
  std::string solver_;
  std::vector<Entry> entries_;
  std::vector<std::string> explicit_;
  std::map<std::string, std::string> refused_;
};

// The per-realization part of a solver: its policy and what it cost to make.
struct Episode {
  env::Policy policy;
  double plan_s = 0;  // wall time to make the policy for this realization (planning)
  nlohmann::json info = nlohmann::json::object();
};

class Solver {
 public:
  virtual ~Solver() = default;
  virtual Capabilities capabilities() const = 0;
  virtual OptionSet& options() = 0;
  // Called once after every given option is set, before validate_options(): a solver whose
  // options come in profiles fills in here what was not given explicitly.
  virtual void finalize_options() {}
  // Cross-field checks after every option is set; "" = valid.
  virtual std::string validate_options() const { return ""; }
  // Before any work: can this solver run on this world with its options (files it would
  // load exist and match)? "" = yes, else the message. Cheap; the CLI exits 2 on a refusal.
  virtual std::string preflight(const env::World& world) const { return ""; }
  // Once per scenario: plan, or train, within the budget.
  virtual Summary prepare(const env::World& world, const Budget& budget) = 0;
  // One realization's policy. Must be safe to call from several threads at once (const);
  // the returned policy is used by one thread.
  virtual Episode episode(const env::World& world, const env::Realization& r) const = 0;
};

// "aco:ants=64:iterations=500" -> name "aco" and its options in order.
struct SolverSpec {
  std::string name;
  std::vector<std::pair<std::string, std::string>> options;
  std::string label() const;  // the spec as text, the solver's column in the tables
};
// Parses "scan,aco:ants=64:iterations=500,ompl+ipopt"; throws OptionError.
std::vector<SolverSpec> parse_solver_list(const std::string& text);

class Registry {
 public:
  using Factory = std::function<std::unique_ptr<Solver>()>;
  void add(const std::string& name, const std::string& description, Factory f);
  // Creates the solver, sets its options and validates them; throws OptionError.
  std::unique_ptr<Solver> create(const SolverSpec& spec) const;
  std::vector<std::string> names() const;
  const std::string& description(const std::string& name) const;
  bool has(const std::string& name) const { return entries_.count(name) != 0; }

 private:
  struct Entry {
    std::string description;
    Factory factory;
  };
  std::map<std::string, Entry> entries_;
};

// The registry with every built-in solver (solvers/list.cmake).
Registry& registry();
void register_builtin_solvers(Registry& r);

}  // namespace tdctm::harness
