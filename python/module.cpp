// The Python module `tdctm`: the environment, a vectorised environment and the world, over the
// public headers only (no logic of its own beyond converting arrays and dicts). Gymnasium's
// names and shapes, without depending on gymnasium:
//   Env(scenario=None, preset=None, overrides={}, fading="rician")
//     reset(seed=None, options=None) -> (obs, info)      seed = realization index (as compare's)
//     step(action) -> (obs, reward, terminated, truncated, info)
//     observation_space / action_space: dicts of low, high, shape, dtype
//     city() -> dict of arrays; inspect(position) -> list of dicts (as `tdctm inspect --json`)
//   VecEnv(n, ...): n environments stepped in C++ per call, auto-reset in the same step (the
//     finished episode's last observation in info["final_observation"]).
//   compare(solvers, K, realizations, ..., policies={"name": fn}, out=None) -> list of dicts
//     keyed by runs.csv's columns; fn(obs, info) -> action runs through the same harness.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <csignal>
#include <map>
#include <set>

#include "tdctm/env/env.hpp"
#include "tdctm/env/world.hpp"
#include "tdctm/harness/budget.hpp"
#include "tdctm/harness/compare.hpp"
#include "tdctm/harness/solver.hpp"
#include "tdctm/scenario/load.hpp"
#include "tdctm/scenario/params.hpp"

namespace py = pybind11;
using namespace tdctm;

namespace {

using F32 = py::array_t<float, py::array::c_style>;
using F64 = py::array_t<double, py::array::c_style>;

// A scalar override as the text scenario::set_by_name reads (bools as true/false).
std::string override_text(const std::string& key, const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v) || py::isinstance<py::str>(v))
    return py::str(v).cast<std::string>();
  throw py::value_error("override " + key + " = " + py::repr(v).cast<std::string>() +
                        ": give a number, a string or a bool");
}

scenario::Params make_params(const std::optional<std::string>& path,
                             const std::optional<std::string>& preset, const py::dict& overrides,
                             const std::string& fading) {
  scenario::Overrides o;
  if (preset) o.preset = *preset;
  o.fading = fading;
  try {
    auto p = scenario::load_scenario(path.value_or(""), o);
    for (const auto& [k, v] : overrides) {
      const auto key = py::str(k).cast<std::string>();
      scenario::set_by_name(p, key, override_text(key, v));
    }
    scenario::validate(p);
    return p;
  } catch (const scenario::ScenarioError& e) {
    throw py::value_error(e.what());
  }
}

env::Action to_action(const double* a) { return {a[0], a[1], a[2]}; }

py::dict space(std::vector<double> low, std::vector<double> high, const char* dtype) {
  py::dict d;
  const auto n = static_cast<py::ssize_t>(low.size());
  d["low"] = py::array_t<double>(n, low.data());
  d["high"] = py::array_t<double>(n, high.data());
  d["shape"] = py::make_tuple(n);
  d["dtype"] = dtype;
  return d;
}

py::dict observation_space(const scenario::Params& p) {
  const int K = p.gts.count;
  std::vector<double> lo(2 * K + 4, 0.0), hi(2 * K + 4, 1.0);
  lo[2 * K + 2] = p.uav.z_min_m / p.uav.z_max_m;
  lo[2 * K + 3] = -env::kZetaFeatureMax;
  hi[2 * K + 3] = env::kZetaFeatureMax;
  return space(lo, hi, "float32");
}

py::dict action_space(const scenario::Params& p) {
  return space({0.0, 0.0, 0.0}, {p.uav.max_speed_mps, std::numbers::pi, 2 * std::numbers::pi},
               "float64");
}

py::array_t<double> vec3(const Vec3& v) {
  const double x[3] = {v.x, v.y, v.z};
  return py::array_t<double>(3, x);
}

// One environment over a shared world.
class PyEnv {
 public:
  PyEnv(std::shared_ptr<const env::World> w) : w_(std::move(w)), e_(w_->params, w_->city, w_->model) {}
  PyEnv(std::optional<std::string> scenario, std::optional<std::string> preset, py::dict overrides,
        std::string fading)
      : PyEnv(std::make_shared<env::World>(make_params(scenario, preset, overrides, fading))) {}

  py::tuple reset(std::optional<long long> seed, std::optional<py::dict> options) {
    int index = next_;
    if (seed) {
      if (*seed < 0 || *seed > 1000000000)
        throw py::value_error("reset: seed = " + std::to_string(*seed) +
                              ": must be in [0, 1000000000] (a realization index)");
      index = static_cast<int>(*seed);
    }
    auto r = env::make_realization(w_->params, w_->city, index);
    if (options) {
      for (const auto& [k, v] : *options) {
        const auto key = py::str(k).cast<std::string>();
        if (key == "start") {
          const auto s = v.cast<std::vector<double>>();
          if (s.size() != 3 || !std::isfinite(s[0]) || !std::isfinite(s[1]) || !std::isfinite(s[2]))
            throw py::value_error("reset: options[\"start\"] must be 3 finite numbers x, y, z (m)");
          r.start = {s[0], s[1], s[2]};
          if (!e_.admissible(r.start))
            throw py::value_error("reset: options[\"start\"] is outside the flight box or inside a building");
        } else {
          throw py::value_error("reset: unknown option \"" + key + "\"; allowed: start");
        }
      }
    }
    next_ = index + 1;
    e_.reset(r);
    last_ = nullptr;
    return py::make_tuple(obs(), info());
  }

  py::tuple step(const py::array_t<double, py::array::c_style | py::array::forcecast>& action) {
    if (action.ndim() != 1 || action.shape(0) != 3)
      throw py::value_error("step: action must have shape (3,) (v m/s, phi rad, theta rad); got " +
                            shape_text(action));
    if (e_.done()) throw std::runtime_error("step: the episode is over; call reset()");
    const env::Action act = to_action(action.data());
    const env::StepInfo* step = nullptr;
    {
      py::gil_scoped_release nogil;  // C++ steps without the GIL
      step = &e_.step(act);  // NaN: std::invalid_argument -> ValueError
    }
    const auto& s = *step;
    last_ = &s;
    const bool terminated = s.done && s.success, truncated = s.done && !s.success;
    return py::make_tuple(obs(), s.reward, terminated, truncated, info());
  }

  F32 obs() const {
    const auto o = e_.observation();
    return F32(static_cast<py::ssize_t>(o.size()), o.data());
  }

  py::dict info() const {
    py::dict d;
    d["position"] = vec3(e_.position());
    py::array_t<bool> served(e_.gt_count());
    auto s = served.mutable_unchecked<1>();
    for (int k = 0; k < e_.gt_count(); ++k) s(k) = e_.served(k);
    d["served"] = served;
    d["step"] = e_.step_index();
    d["realization"] = e_.realization().index;
    d["mission_time_s"] = e_.metrics().mission_time_s;
    d["hover_s"] = last_ ? last_->hover_s : 0.0;
    d["moved"] = last_ ? last_->moved : true;
    d["woken"] = last_ ? std::vector<int>(last_->woken.begin(), last_->woken.end()) : std::vector<int>{};
    d["success"] = e_.metrics().success;
    d["energy_j"] = e_.metrics().energy_j;  // propulsion energy so far
    return d;
  }

  py::dict city() const {
    py::dict d;
    const auto& c = w_->city;
    F64 b({static_cast<py::ssize_t>(c.buildings().size()), py::ssize_t{5}});
    auto bb = b.mutable_unchecked<2>();
    for (size_t i = 0; i < c.buildings().size(); ++i) {
      const auto& x = c.buildings()[i];
      bb(i, 0) = x.x0, bb(i, 1) = x.y0, bb(i, 2) = x.x1, bb(i, 3) = x.y1, bb(i, 4) = x.h;
    }
    F64 g({static_cast<py::ssize_t>(c.gt_count()), py::ssize_t{2}});
    auto gg = g.mutable_unchecked<2>();
    for (int k = 0; k < c.gt_count(); ++k) gg(k, 0) = c.gt(k).x, gg(k, 1) = c.gt(k).y;
    d["area_m"] = c.area_m();
    d["buildings"] = b;  // columns x0, y0, x1, y1, height
    d["gts"] = g;        // columns x, y
    d["scenario_hash"] = w_->hash;
    return d;
  }

  // What `tdctm inspect --json` lists per GT (los_only mode).
  py::list inspect(const std::vector<double>& q3) const {
    if (q3.size() != 3) throw py::value_error("inspect: position must be 3 numbers x, y, z (m)");
    const Vec3 q{q3[0], q3[1], q3[2]};
    const auto& p = w_->params;
    py::list out;
    for (int k = 0; k < w_->city.gt_count(); ++k) {
      const Vec3 g = w_->city.gt(k);
      const bool los = w_->city.los(g, q);
      const double d = dist(q, g);
      const double rho1 = w_->los_model.rho1_los_only(q, k, los);
      py::dict x;
      x["k"] = k;
      x["los"] = los;
      x["distance_m"] = d;
      x["pathloss_db"] = channel::pathloss_db(d, p.channel.carrier_hz,
                                              los ? p.channel.eta_los_db : p.channel.eta_nlos_db);
      x["snr_broadcast_db"] = 10 * std::log10(rho1);
      x["wakes"] = rho1 >= w_->los_model.threshold();
      out.append(x);
    }
    return out;
  }

  const env::World& world() const { return *w_; }
  env::Env& env() { return e_; }
  int& next() { return next_; }

  static std::string shape_text(const py::array& a) {
    std::ostringstream os;
    os << "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) os << (i ? ", " : "") << a.shape(i);
    os << (a.ndim() == 1 ? ",)" : ")");
    return os.str();
  }

 private:
  std::shared_ptr<const env::World> w_;
  env::Env e_;
  int next_ = 0;
  const env::StepInfo* last_ = nullptr;
};

// n environments over one world, stepped in C++; realizations handed out in order from a
// shared counter (sub-environment i starts realization seed + i), so a run is repeatable.
class PyVecEnv {
 public:
  PyVecEnv(int n, std::optional<std::string> scenario, std::optional<std::string> preset,
           py::dict overrides, std::string fading) {
    if (n < 1) throw py::value_error("VecEnv: n = " + std::to_string(n) + ": must be >= 1");
    w_ = std::make_shared<env::World>(make_params(scenario, preset, overrides, fading));
    for (int i = 0; i < n; ++i) envs_.push_back(std::make_unique<env::Env>(w_->params, w_->city, w_->model));
    dim_ = envs_[0]->state_dim();
  }

  int num_envs() const { return static_cast<int>(envs_.size()); }

  py::tuple reset(std::optional<long long> seed) {
    if (seed && (*seed < 0 || *seed > 1000000000))
      throw py::value_error("reset: seed must be in [0, 1000000000] (a realization index)");
    next_ = seed ? static_cast<int>(*seed) : next_;
    for (auto& e : envs_) e->reset(env::make_realization(w_->params, w_->city, next_++));
    F32 obs({static_cast<py::ssize_t>(envs_.size()), static_cast<py::ssize_t>(dim_)});
    write_obs(obs);
    return py::make_tuple(obs, info_arrays());
  }

  py::tuple step(const py::array_t<double, py::array::c_style | py::array::forcecast>& actions) {
    const auto n = static_cast<py::ssize_t>(envs_.size());
    if (actions.ndim() != 2 || actions.shape(0) != n || actions.shape(1) != 3)
      throw py::value_error("step: actions must have shape (" + std::to_string(n) +
                            ", 3); got " + PyEnv::shape_text(actions));
    const double* a = actions.data();
    for (py::ssize_t i = 0; i < 3 * n; ++i)
      if (!std::isfinite(a[i]))
        throw py::value_error("step: actions[" + std::to_string(i / 3) + ", " +
                              std::to_string(i % 3) + "] is not finite");
    F32 obs({n, static_cast<py::ssize_t>(dim_)}), final_obs({n, static_cast<py::ssize_t>(dim_)});
    py::array_t<double> reward(n), mission(n);
    py::array_t<bool> term(n), trunc(n);
    py::array_t<int> final_real(n);
    float* fo = final_obs.mutable_data();
    std::fill(fo, fo + n * dim_, std::nanf(""));
    {
      py::gil_scoped_release nogil;  // the loop below touches no Python object
      double* r = reward.mutable_data();
      double* mt = mission.mutable_data();
      bool* te = term.mutable_data();
      bool* tr = trunc.mutable_data();
      int* fr = final_real.mutable_data();
      for (py::ssize_t i = 0; i < n; ++i) {
        auto& e = *envs_[i];
        const auto& s = e.step(to_action(a + 3 * i));
        r[i] = s.reward;
        te[i] = s.done && s.success;
        tr[i] = s.done && !s.success;
        mt[i] = e.metrics().mission_time_s;
        fr[i] = -1;
        if (s.done) {
          const auto o = e.observation();
          std::copy(o.begin(), o.end(), fo + i * dim_);
          fr[i] = e.realization().index;
          e.reset(env::make_realization(w_->params, w_->city, next_++));
        }
      }
    }
    write_obs(obs);
    py::dict info = info_arrays();
    info["final_observation"] = final_obs;     // rows of the episodes that ended (else NaN)
    info["final_realization"] = final_real;    // their realization (else -1)
    info["final_mission_time_s"] = mission;    // their mission time (before the reset)
    return py::make_tuple(obs, reward, term, trunc, info);
  }

  py::dict observation_space_() const { return observation_space(w_->params); }
  py::dict action_space_() const { return action_space(w_->params); }

 private:
  void write_obs(F32& obs) const {
    float* o = obs.mutable_data();
    for (size_t i = 0; i < envs_.size(); ++i) {
      const auto s = envs_[i]->observation();
      std::copy(s.begin(), s.end(), o + i * dim_);
    }
  }
  py::dict info_arrays() const {
    const auto n = static_cast<py::ssize_t>(envs_.size());
    py::array_t<int> real(n), step(n);
    for (py::ssize_t i = 0; i < n; ++i) {
      real.mutable_data()[i] = envs_[i]->realization().index;
      step.mutable_data()[i] = envs_[i]->step_index();
    }
    py::dict d;
    d["realization"] = real;
    d["step"] = step;
    return d;
  }

  std::shared_ptr<env::World> w_;
  std::vector<std::unique_ptr<env::Env>> envs_;
  int dim_ = 0;
  int next_ = 0;
};

// Python policies as solvers: fn(obs, info) -> action, called with the GIL held. The callables
// live here (a reference held) while a compare() runs; the registry's factory looks them up.
std::map<std::string, PyObject*>& py_policies() {
  static std::map<std::string, PyObject*> m;
  return m;
}
// Names this module registered as Python policies (they may be passed again later).
std::set<std::string>& py_names() {
  static std::set<std::string> s;
  return s;
}

class PyPolicySolver final : public harness::Solver {
 public:
  explicit PyPolicySolver(std::string name) : name_(std::move(name)), set_(name_) {}
  harness::Capabilities capabilities() const override { return {}; }
  harness::OptionSet& options() override { return set_; }
  harness::Summary prepare(const env::World&, const harness::Budget&) override {
    harness::Summary s;
    s.message = "Python policy " + name_;
    return s;
  }
  harness::Episode episode(const env::World&, const env::Realization&) const override {
    const auto it = py_policies().find(name_);
    if (it == py_policies().end())
      throw std::runtime_error("Python policy " + name_ + " is not given in this call (pass it in policies=)");
    PyObject* fn = it->second;
    const std::string name = name_;
    harness::Episode ep;
    ep.policy = [fn, name](const env::Env& e) -> env::Action {
      py::gil_scoped_acquire gil;
      try {
        const auto o = e.observation();
        F32 obs(static_cast<py::ssize_t>(o.size()), o.data());
        py::dict info;
        info["position"] = vec3(e.position());
        py::array_t<bool> served(e.gt_count());
        for (int k = 0; k < e.gt_count(); ++k) served.mutable_data()[k] = e.served(k);
        info["served"] = served;
        info["step"] = e.step_index();
        info["realization"] = e.realization().index;
        info["mission_time_s"] = e.metrics().mission_time_s;
        py::object out = py::reinterpret_borrow<py::object>(fn)(obs, info);
        const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(out);
        if (!a || a.size() != 3)
          throw std::runtime_error("policy " + name + " returned " +
                                   py::repr(out).cast<std::string>() +
                                   "; an action is 3 numbers (v, phi, theta)");
        return {a.data()[0], a.data()[1], a.data()[2]};
      } catch (py::error_already_set& err) {
        // The run fails with the Python message; the comparison goes on.
        throw std::runtime_error("policy " + name + " raised " + std::string(err.what()));
      }
    };
    return ep;
  }

 private:
  std::string name_;
  harness::OptionSet set_;
};

py::object num_or_none(double v) { return std::isfinite(v) ? py::object(py::float_(v)) : py::none(); }

py::list compare(std::vector<std::string> solvers, std::optional<std::vector<int>> Ks,
                 int realizations, std::optional<std::string> scenario,
                 std::optional<std::string> preset, py::dict overrides, std::string fading,
                 py::dict policies, std::optional<std::string> out, int jobs, bool progress,
                 bool resume) {
  if (realizations < 1) throw py::value_error("compare: realizations must be >= 1");
  harness::CompareConfig cfg;
  const auto base = make_params(scenario, preset, overrides, fading);
  if (Ks && !Ks->empty()) {
    for (int K : *Ks) {
      auto p = base;
      try {
        scenario::set_by_name(p, "gts.count", std::to_string(K));
        scenario::validate(p);
      } catch (const scenario::ScenarioError& e) {
        throw py::value_error(e.what());
      }
      cfg.scenarios.push_back(p);
      cfg.scenario_labels.push_back("K=" + std::to_string(K));
    }
  } else {
    cfg.scenarios.push_back(base);
    cfg.scenario_labels.push_back("default");
  }
  // The Python policies, registered by name (once; a later call may pass another callable).
  // They are known only during this call: a later call that names one without passing it
  // fails that solver's runs ("not given") instead of calling a released object.
  std::vector<py::object> keep;
  struct Forget {
    std::vector<std::string> names;
    ~Forget() {
      for (const auto& n : names) py_policies().erase(n);
    }
  } forget;
  for (const auto& [k, fn] : policies) {
    const auto name = py::str(k).cast<std::string>();
    if (!PyCallable_Check(fn.ptr()))
      throw py::value_error("compare: policies[\"" + name + "\"] is not callable");
    if (harness::registry().has(name) && !py_names().count(name))
      throw py::value_error("compare: policy name \"" + name + "\" is a built-in solver's; choose another");
    if (name.find_first_of(":,") != std::string::npos)
      throw py::value_error("compare: policy name \"" + name + "\" may not contain ':' or ','");
    if (!harness::registry().has(name)) {
      harness::registry().add(name, "Python policy", [name] { return std::make_unique<PyPolicySolver>(name); });
      py_names().insert(name);
    }
    keep.push_back(py::reinterpret_borrow<py::object>(fn));
    py_policies()[name] = fn.ptr();
    forget.names.push_back(name);
    solvers.push_back(name);
  }
  if (solvers.empty()) throw py::value_error("compare: no solver and no policy given");
  std::string list;
  for (const auto& s : solvers) list += (list.empty() ? "" : ",") + s;
  try {
    cfg.solvers = harness::parse_solver_list(list);
    for (const auto& s : cfg.solvers) harness::registry().create(s);  // unknown names, bad options
  } catch (const std::exception& e) {
    throw py::value_error(std::string("compare: ") + e.what());
  }
  cfg.realizations = realizations;
  cfg.jobs = jobs;
  cfg.progress = progress;
  cfg.out_dir = out.value_or("");
  cfg.resume = resume;
  cfg.write_trajectories = true;
  cfg.command_line = "tdctm.compare(solvers=" + list + ")";
  // Ctrl-C: tdctm's handler while the comparison runs (it stops at the next safe point, with
  // the finished runs in the journal), Python's again afterwards, then KeyboardInterrupt.
  struct sigaction old_int {}, old_term {};
  sigaction(SIGINT, nullptr, &old_int);
  sigaction(SIGTERM, nullptr, &old_term);
  harness::clear_interrupt();
  harness::install_interrupt_handler();
  harness::CompareResult r;
  std::string error;
  {
    py::gil_scoped_release nogil;
    try {
      r = harness::run_compare(cfg);
      if (!r.interrupted && !cfg.out_dir.empty()) harness::write_outputs(cfg, r);
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  const bool stopped = r.interrupted;
  harness::clear_interrupt();
  if (!error.empty()) throw std::runtime_error("compare: " + error);
  if (stopped) {
    PyErr_SetString(PyExc_KeyboardInterrupt,
                    cfg.out_dir.empty() ? "compare interrupted"
                                        : ("compare interrupted; the finished runs are in " +
                                           cfg.out_dir + "/.partial, resume=True continues").c_str());
    throw py::error_already_set();
  }
  py::list rows;
  for (const auto& x : r.runs) {
    const auto& sr = r.solvers[x.scenario][x.solver];
    const auto& p = cfg.scenarios[x.scenario];
    py::dict d;
    d["scenario"] = cfg.scenario_labels[x.scenario];
    d["scenario_hash"] = r.scenario_hashes[x.scenario];
    d["K"] = p.gts.count;
    d["solver"] = sr.spec.label();
    d["realization"] = x.realization;
    d["start_x"] = x.start.x, d["start_y"] = x.start.y, d["start_z"] = x.start.z;
    d["fading_seed"] = x.fading_seed;
    d["status"] = x.status;
    d["error"] = x.error;
    d["success"] = x.success() ? 1 : 0;
    d["mission_time_s"] = x.metrics.mission_time_s;
    d["steps"] = x.metrics.steps;
    d["flight_distance_m"] = x.metrics.flight_distance_m;
    d["hover_time_s"] = x.metrics.hover_time_s;
    d["served"] = x.metrics.served;
    d["gts"] = p.gts.count;
    d["violations"] = x.metrics.violations;
    d["energy_j"] = x.metrics.energy_j;
    d["lower_bound_s"] = num_or_none(x.lower_bound_s);
    d["ratio_to_bound"] = num_or_none(x.ratio_to_bound());
    d["prepare_s"] = sr.summary.wall_s;
    d["plan_s"] = x.plan_s;
    d["act_s"] = x.act_s;
    d["decision_us"] = x.decision_us;
    d["rank"] = x.rank;
    d["belief"] = x.scenario < static_cast<int>(r.belief_labels.size()) ? r.belief_labels[x.scenario] : "truth";
    d["belief_hash"] = x.scenario < static_cast<int>(r.belief_hashes.size()) ? r.belief_hashes[x.scenario] : "truth";
    // The learner's training seed (runs.csv's train_seed); None for a solver that does not train.
    if (const long seed = harness::train_seed(sr); seed >= 0)
      d["train_seed"] = seed;
    else
      d["train_seed"] = py::none();
    rows.append(d);
  }
  return rows;
}

}  // namespace

PYBIND11_MODULE(tdctm, m) {
  m.doc() = "tdctm: 3D trajectory design of a multi-antenna UAV serving ground terminals "
            "(the environment of docs/model.md; Gymnasium-style, without gymnasium)";
  py::class_<PyEnv>(m, "Env")
      .def(py::init<std::optional<std::string>, std::optional<std::string>, py::dict, std::string>(),
           py::arg("scenario") = py::none(), py::arg("preset") = py::none(),
           py::arg("overrides") = py::dict(), py::arg("fading") = "rician",
           "scenario: a TOML file (docs/model.md section 9) or None for the paper's; preset: a city preset; "
           "overrides: dotted keys (\"gts.count\": 10); fading: rician | los_only")
      .def("reset", &PyEnv::reset, py::arg("seed") = py::none(), py::arg("options") = py::none(),
           "Start realization `seed` (compare's realization of that index; default: the next one). "
           "options: {\"start\": [x, y, z]}. Returns (obs, info).")
      .def("step", &PyEnv::step, py::arg("action"),
           "action = (v m/s, phi rad from +z, theta rad from +x). Returns (obs, reward, "
           "terminated, truncated, info).")
      .def_property_readonly("observation_space",
                             [](const PyEnv& e) { return observation_space(e.world().params); })
      .def_property_readonly("action_space",
                             [](const PyEnv& e) { return action_space(e.world().params); })
      .def_property_readonly("scenario_hash", [](const PyEnv& e) { return e.world().hash; })
      .def_property_readonly("gt_count", [](const PyEnv& e) { return e.world().city.gt_count(); })
      .def("city", &PyEnv::city, "Buildings (x0, y0, x1, y1, height) and GTs (x, y) as arrays")
      .def("inspect", &PyEnv::inspect, py::arg("position"),
           "Line of sight, distance, path loss, broadcast SNR and wake-up of every GT from "
           "position, in the los_only mode (as `tdctm inspect --json`)");
  py::class_<PyVecEnv>(m, "VecEnv")
      .def(py::init<int, std::optional<std::string>, std::optional<std::string>, py::dict, std::string>(),
           py::arg("n"), py::arg("scenario") = py::none(), py::arg("preset") = py::none(),
           py::arg("overrides") = py::dict(), py::arg("fading") = "rician")
      .def_property_readonly("num_envs", &PyVecEnv::num_envs)
      .def("reset", &PyVecEnv::reset, py::arg("seed") = py::none(),
           "Sub-environment i starts realization seed + i. Returns (obs (n, dim), info).")
      .def("step", &PyVecEnv::step, py::arg("actions"),
           "actions (n, 3). Returns (obs, rewards, terminated, truncated, info); a finished "
           "sub-environment is reset in the same call (its last observation in "
           "info[\"final_observation\"]).")
      .def_property_readonly("observation_space", &PyVecEnv::observation_space_)
      .def_property_readonly("action_space", &PyVecEnv::action_space_);
  m.def("compare", &compare, py::arg("solvers") = std::vector<std::string>{},
        py::arg("K") = py::none(), py::arg("realizations") = 25, py::arg("scenario") = py::none(),
        py::arg("preset") = py::none(), py::arg("overrides") = py::dict(),
        py::arg("fading") = "rician", py::arg("policies") = py::dict(), py::arg("out") = py::none(),
        py::arg("jobs") = 0, py::arg("progress") = false, py::arg("resume") = false,
        "Runs `tdctm compare` in-process: solvers as the CLI names them (\"aco:ants=64\"), "
        "policies {name: fn(obs, info) -> action} through the same harness and realizations; "
        "returns the runs as dicts keyed by runs.csv's columns, and writes the CLI's files "
        "when out is given.");
  m.def("solvers", [] { return harness::registry().names(); }, "Names of the registered solvers");
}
