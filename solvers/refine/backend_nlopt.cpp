// NLopt backends: SLSQP (exact gradients, dense quasi-Newton QP subproblems) and COBYLA
// (derivative-free: linear interpolation models of the objective and of every constraint in a
// shrinking trust region). Both take the range constraints as one vector constraint and the
// flight box as bounds. NLopt counts objective evaluations, not iterations.
#include <algorithm>
#include <cmath>
#include <nlopt.hpp>

#include "refine/problem.hpp"

namespace tdctm::refine::detail {

namespace {

// Returned instead of +inf (a singular ZF group): both algorithms reject the point in their
// step acceptance, whereas an infinity can turn their models into NaN.
constexpr double kHuge = 1e12;

// The callbacks' data: the problem and the constraint Jacobian buffer (allocated once).
struct Context {
  const Problem* p;
  std::vector<double> jac;
};

double objective(unsigned n, const double* x, double* grad, void* data) {
  const auto& p = *static_cast<Context*>(data)->p;
  const double f = p.objective(x, grad);
  if (std::isfinite(f)) return f;
  if (grad) std::fill(grad, grad + n, 0.0);
  return kHuge;
}

void constraints(unsigned m, double* c, unsigned n, const double* x, double* grad, void* data) {
  auto& ctx = *static_cast<Context*>(data);
  const auto& p = *ctx.p;
  if (!grad) {
    p.constraint_values(x, c, nullptr);
    return;
  }
  // NLopt wants the dense m x n Jacobian; each row has 3 nonzeros.
  std::fill(grad, grad + static_cast<size_t>(m) * n, 0.0);
  p.constraint_values(x, c, ctx.jac.data());
  const auto& cons = p.constraints();
  for (unsigned j = 0; j < m; ++j)
    for (int k = 0; k < 3; ++k) grad[j * n + 3 * cons[j].point + k] = ctx.jac[3 * j + k];
}

const char* name(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS:
      return "SUCCESS";
    case nlopt::STOPVAL_REACHED:
      return "STOPVAL_REACHED";
    case nlopt::FTOL_REACHED:
      return "FTOL_REACHED";
    case nlopt::XTOL_REACHED:
      return "XTOL_REACHED";
    case nlopt::MAXEVAL_REACHED:
      return "MAXEVAL_REACHED";
    case nlopt::MAXTIME_REACHED:
      return "MAXTIME_REACHED";
    default:
      return "FAILURE";
  }
}

}  // namespace

BackendReport solve_nlopt(const Problem& p, std::vector<double>& x, const RefineOptions& o,
                          bool derivative_free) {
  BackendReport r;
  const unsigned n = p.num_vars();
  const std::string algo = derivative_free ? "cobyla" : "slsqp";
  nlopt::opt opt(derivative_free ? nlopt::LN_COBYLA : nlopt::LD_SLSQP, n);
  opt.set_lower_bounds(std::vector<double>(p.lower(), p.lower() + n));
  opt.set_upper_bounds(std::vector<double>(p.upper(), p.upper() + n));
  Context ctx{&p, std::vector<double>(3 * p.num_constraints())};
  opt.set_min_objective(objective, &ctx);
  if (p.num_constraints() > 0) {
    // Normalised constraints: a tolerance of 1e-10 is 1e-10 R^2 in squared distance.
    opt.add_inequality_mconstraint(constraints, &ctx,
                                   std::vector<double>(p.num_constraints(), 1e-10));
  }
  opt.set_ftol_rel(1e-4 * o.tolerance);
  opt.set_xtol_rel(o.tolerance);
  opt.set_maxeval(o.max_evaluations);
  if (o.time_limit_s > 0) opt.set_maxtime(o.time_limit_s);
  if (derivative_free) {
    // First trust-region radius: 10 m per coordinate, a small move relative to the discs
    // (about 190 m) but enough for the linear models to see the legs' directions.
    opt.set_initial_step(std::vector<double>(n, 10.0));
  }
  const std::vector<double> x0 = x;
  double f = 0;
  try {
    const nlopt::result res = opt.optimize(x, f);
    r.message = "nlopt " + algo + ": " + name(res);
    r.status = res == nlopt::MAXEVAL_REACHED   ? "iteration_limit"
               : res == nlopt::MAXTIME_REACHED ? "time_limit"
                                               : "converged";
  } catch (const nlopt::roundoff_limited&) {
    // Converged as far as floating point allows: x holds NLopt's last point.
    r.message = "nlopt " + algo + ": ROUNDOFF_LIMITED";
    r.status = "converged";
  } catch (const std::exception& e) {
    r.message = "nlopt " + algo + ": " + e.what();
    r.status = "failed";
  }
  if (!std::all_of(x.begin(), x.end(), [](double v) { return std::isfinite(v); })) {
    x = x0;
    r.status = "failed";
    r.message += " (non-finite point; input kept)";
  }
  r.iterations = opt.get_numevals();
  return r;
}

}  // namespace tdctm::refine::detail
