// Ipopt backend: a TNLP with the exact objective gradient, the range constraints
// |q - w|^2 / R^2 - 1 <= 0 (3 Jacobian entries each) and the flight box as variable bounds.
// Hessian (option ipopt_hessian): "exact" gives Ipopt the Lagrangian's Hessian (analytic for
// flight and constraints, central differences of the analytic gradient for the hover), so
// it takes Newton steps; "limited-memory" leaves it to Ipopt's L-BFGS approximation.
#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <algorithm>
#include <cmath>
#include <mutex>

#include "refine/problem.hpp"

namespace tdctm::refine::detail {

namespace {

using Ipopt::Index;
using Ipopt::Number;

class RefineTnlp final : public Ipopt::TNLP {
 public:
  RefineTnlp(const Problem& p, std::vector<double>& x, bool exact_hessian)
      : p_(p), x_(x), c_(p.num_constraints()), exact_(exact_hessian) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = p_.num_vars();
    m = p_.num_constraints();
    nnz_jac = 3 * m;
    nnz_h = exact_ ? p_.hessian_nnz() : 0;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* xl, Number* xu, Index m, Number* gl, Number* gu) override {
    std::copy_n(p_.lower(), n, xl);
    std::copy_n(p_.upper(), n, xu);
    std::fill_n(gl, m, -2e19);  // below nlp_lower_bound_inf: no lower bound
    std::fill_n(gu, m, 0.0);
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index,
                          bool init_lambda, Number*) override {
    if (init_z || init_lambda) return false;
    if (init_x) std::copy_n(x_.data(), n, x);
    return true;
  }
  bool eval_f(Index, const Number* x, bool, Number& f) override {
    f = p_.objective(x, nullptr);
    return std::isfinite(f);  // false: Ipopt shortens the step
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* g) override {
    return std::isfinite(p_.objective(x, g));
  }
  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    p_.constraint_values(x, g, nullptr);
    return true;
  }
  bool eval_jac_g(Index, const Number* x, bool, Index m, Index, Index* row, Index* col,
                  Number* values) override {
    if (!values) {
      const auto& cons = p_.constraints();
      for (Index j = 0; j < m; ++j)
        for (int c = 0; c < 3; ++c) {
          row[3 * j + c] = j;
          col[3 * j + c] = 3 * cons[j].point + c;
        }
      return true;
    }
    p_.constraint_values(x, c_.data(), values);
    return true;
  }
  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number* lambda, bool,
              Index, Index* row, Index* col, Number* values) override {
    if (!exact_) return false;
    if (!values) {
      p_.hessian_structure(row, col);
      return true;
    }
    return p_.hessian_values(x, obj_factor, lambda, values);
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    iterations = iter;
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*,
                         const Number*, Index, const Number*, const Number*, Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    bool finite = true;
    for (Index i = 0; i < n; ++i) finite = finite && std::isfinite(x[i]);
    if (finite) std::copy_n(x, n, x_.data());
  }

  int iterations = 0;

 private:
  const Problem& p_;
  std::vector<double>& x_;
  std::vector<double> c_;
  bool exact_;
};

const char* name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop:
      return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option:
      return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    default:
      return "Ipopt_Error";
  }
}

// MUMPS, Ipopt 3.11's linear solver, keeps global state and is not thread-safe (Ipopt 3.14
// added its own lock for this; see coin-or/Ipopt#733): one Ipopt solve at a time per process.
std::mutex ipopt_mutex;

}  // namespace

BackendReport solve_ipopt(const Problem& p, std::vector<double>& x, const RefineOptions& o) {
  BackendReport r;
  const bool exact = o.ipopt_hessian == "exact";
  Ipopt::SmartPtr<RefineTnlp> nlp = new RefineTnlp(p, x, exact);
  std::lock_guard lock(ipopt_mutex);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  auto opt = app->Options();
  opt->SetIntegerValue("print_level", 0);
  opt->SetStringValue("sb", "yes");  // no banner
  opt->SetStringValue("hessian_approximation", exact ? "exact" : "limited-memory");
  opt->SetStringValue("mu_strategy", "adaptive");
  opt->SetNumericValue("tol", o.tolerance);
  // Constraints are normalised (|q - w|^2 / R^2 - 1), so this is a relative range error.
  opt->SetNumericValue("constr_viol_tol", std::max(o.tolerance, 1e-12));
  opt->SetIntegerValue("max_iter", o.max_iterations);
  if (o.time_limit_s > 0) opt->SetNumericValue("max_cpu_time", o.time_limit_s);
  if (app->Initialize() != Ipopt::Solve_Succeeded) {
    r.status = "failed";
    r.message = "Ipopt initialisation failed";
    return r;
  }
  const auto s = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
  r.iterations = nlp->iterations;
  r.message = std::string("ipopt: ") + name(s);
  switch (s) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Solved_To_Acceptable_Level:
      r.status = "converged";
      break;
    case Ipopt::Maximum_Iterations_Exceeded:
      r.status = "iteration_limit";
      break;
    case Ipopt::Maximum_CpuTime_Exceeded:
      r.status = "time_limit";
      break;
    default:
      r.status = "failed";
  }
  return r;
}

}  // namespace tdctm::refine::detail
