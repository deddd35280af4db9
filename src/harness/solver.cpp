#include "tdctm/harness/solver.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace tdctm::harness {

const char* to_string(Status s) {
  switch (s) {
    case Status::kSolved: return "solved";
    case Status::kApproximate: return "approximate";
    case Status::kTimeout: return "timeout";
    case Status::kInfeasible: return "infeasible";
    case Status::kFailed: return "failed";
  }
  return "?";
}

std::string Summary::brief() const {
  std::ostringstream os;
  os << to_string(status) << " in " << wall_s << " s, " << iterations << " iterations";
  if (!message.empty()) os << ": " << message;
  return os.str();
}

namespace {
std::string fmt(double v) {
  std::ostringstream os;
  os.precision(12);
  os << v;
  return os.str();
}
}  // namespace

void OptionSet::add(const std::string& key, int* v, int lo, int hi, const std::string& help) {
  entries_.push_back({key, help, v, double(lo), double(hi), {}});
}
void OptionSet::add(const std::string& key, long* v, long lo, long hi, const std::string& help) {
  entries_.push_back({key, help, v, double(lo), double(hi), {}});
}
void OptionSet::add(const std::string& key, double* v, double lo, double hi,
                    const std::string& help) {
  entries_.push_back({key, help, v, lo, hi, {}});
}
void OptionSet::add(const std::string& key, bool* v, const std::string& help) {
  entries_.push_back({key, help, v, 0, 1, {"true", "false"}});
}
void OptionSet::add(const std::string& key, std::string* v, std::vector<std::string> allowed,
                    const std::string& help) {
  entries_.push_back({key, help, v, 0, 0, std::move(allowed)});
}

void OptionSet::set(const std::string& key, const std::string& value, bool explicit_choice) {
  const Entry* e = nullptr;
  for (const auto& x : entries_)
    if (x.key == key) e = &x;
  if (!e) {
    if (auto r = refused_.find(key); r != refused_.end())
      throw OptionError("solver " + solver_ + ": option " + key + " = \"" + value + "\": " +
                        r->second);
    std::string known;
    for (const auto& x : entries_) known += (known.empty() ? "" : ", ") + x.key;
    throw OptionError("solver " + solver_ + ": unknown option \"" + key + "\"; known: " +
                      (known.empty() ? "(none)" : known));
  }
  const std::string where = "solver " + solver_ + ": option " + key + " = \"" + value + "\": ";
  if (explicit_choice && !was_set(key)) explicit_.push_back(key);
  auto range = [&] { return "[" + fmt(e->lo) + ", " + fmt(e->hi) + "]"; };
  if (auto p = std::get_if<std::string*>(&e->ptr)) {
    if (!e->allowed.empty() &&
        std::find(e->allowed.begin(), e->allowed.end(), value) == e->allowed.end()) {
      std::string a;
      for (const auto& x : e->allowed) a += (a.empty() ? "" : ", ") + x;
      throw OptionError(where + "allowed: " + a);
    }
    **p = value;
    return;
  }
  if (auto p = std::get_if<bool*>(&e->ptr)) {
    if (value == "true" || value == "1" || value == "yes") **p = true;
    else if (value == "false" || value == "0" || value == "no") **p = false;
    else throw OptionError(where + "allowed: true, false");
    return;
  }
  errno = 0;
  char* end = nullptr;
  if (auto p = std::get_if<double*>(&e->ptr)) {
    const double v = std::strtod(value.c_str(), &end);
    if (value.empty() || *end || errno == ERANGE || !std::isfinite(v))
      throw OptionError(where + "must be a finite number in " + range());
    if (v < e->lo || v > e->hi) throw OptionError(where + "allowed: " + range());
    **p = v;
    return;
  }
  const long long v = std::strtoll(value.c_str(), &end, 10);
  if (value.empty() || *end || errno == ERANGE)
    throw OptionError(where + "must be an integer in " + range());
  if (v < e->lo || v > e->hi) throw OptionError(where + "allowed: " + range());
  if (auto p = std::get_if<int*>(&e->ptr)) **p = static_cast<int>(v);
  else **std::get_if<long*>(&e->ptr) = static_cast<long>(v);
}

void OptionSet::tag(std::initializer_list<const char*> keys, OptionKind k) {
  for (const char* key : keys) {
    auto it = std::find_if(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.key == key; });
    if (it == entries_.end())
      throw std::logic_error("solver " + solver_ + ": tag of unknown option " + key);
    it->kind = k;
  }
}

OptionKind OptionSet::kind(const std::string& key) const {
  for (const auto& e : entries_)
    if (e.key == key) return e.kind;
  throw std::logic_error("solver " + solver_ + ": no option " + key);
}

nlohmann::json OptionSet::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& e : entries_)
    std::visit([&](auto* p) { j[e.key] = *p; }, e.ptr);
  return j;
}

std::string OptionSet::help() const {
  std::ostringstream os;
  // Grouped by kind when a solver tags its options: what a run needs first (files, episodes,
  // progress), then what defines a trained model, how it is flown, and the algorithm's knobs.
  bool tagged = false;
  for (const auto& e : entries_) tagged = tagged || e.kind != OptionKind::kAlgorithm;
  static const std::pair<OptionKind, const char*> kGroups[] = {
      {OptionKind::kRun, "run: files, budget, progress"},
      {OptionKind::kDefinition, "definition: what the model sees and how it acts"},
      {OptionKind::kFlight, "flight: how a trained model's observation is built when flown"},
      {OptionKind::kAlgorithm, "algorithm"}};
  for (const auto& [kind, title] : kGroups) {
    bool header = false;
    for (const auto& e : entries_) {
      if (e.kind != kind) continue;
      if (tagged && !header) os << "  -- " << title << "\n";
      header = true;
      os << "  " << e.key << " = ";
      std::visit([&](auto* p) { os << nlohmann::json(*p).dump(); }, e.ptr);
      if (!e.allowed.empty()) {
        os << "  {";
        for (size_t i = 0; i < e.allowed.size(); ++i) os << (i ? "|" : "") << e.allowed[i];
        os << "}";
      } else if (!std::holds_alternative<bool*>(e.ptr) && !std::holds_alternative<std::string*>(e.ptr)) {
        os << "  [" << fmt(e.lo) << ", " << fmt(e.hi) << "]";  // free text has no range
      }
      os << "\n      " << e.help << "\n";
    }
  }
  return os.str();
}

std::string SolverSpec::label() const {
  std::string s = name;
  for (const auto& [k, v] : options) s += ":" + k + "=" + v;
  return s;
}

std::vector<SolverSpec> parse_solver_list(const std::string& text) {
  std::vector<SolverSpec> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) throw OptionError("--solvers \"" + text + "\": empty solver name");
    std::stringstream is(item);
    std::string part;
    SolverSpec spec;
    std::getline(is, spec.name, ':');
    while (std::getline(is, part, ':')) {
      const auto eq = part.find('=');
      if (eq == std::string::npos || eq == 0)
        throw OptionError("--solvers: \"" + part + "\" in \"" + item +
                          "\" is not key=value (write name:key=value:key=value)");
      spec.options.emplace_back(part.substr(0, eq), part.substr(eq + 1));
    }
    out.push_back(std::move(spec));
  }
  if (out.empty()) throw OptionError("--solvers: give at least one solver");
  return out;
}

void Registry::add(const std::string& name, const std::string& description, Factory f) {
  entries_[name] = {description, std::move(f)};
}

std::unique_ptr<Solver> Registry::create(const SolverSpec& spec) const {
  auto it = entries_.find(spec.name);
  if (it == entries_.end()) {
    std::string known;
    for (const auto& [n, e] : entries_) known += (known.empty() ? "" : ", ") + n;
    throw OptionError("unknown solver \"" + spec.name + "\"; known: " + known);
  }
  auto s = it->second.factory();
  for (const auto& [k, v] : spec.options) s->options().set(k, v);
  s->finalize_options();
  if (auto err = s->validate_options(); !err.empty())
    throw OptionError("solver " + spec.name + ": " + err);
  return s;
}

std::vector<std::string> Registry::names() const {
  std::vector<std::string> out;
  for (const auto& [n, e] : entries_) out.push_back(n);
  return out;
}

const std::string& Registry::description(const std::string& name) const {
  return entries_.at(name).description;
}

Registry& registry() {
  static Registry r = [] {
    Registry x;
    register_builtin_solvers(x);
    return x;
  }();
  return r;
}

}  // namespace tdctm::harness
