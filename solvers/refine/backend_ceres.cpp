// Ceres backend: the refinement as robust nonlinear least squares, cost = 1/2 sum rho(|r|^2).
//
// - Leg k (q_{k-1} -> q_k): residual r = sqrt(w) (q_k - q_{k-1}) (3 values) under
//   SoftLOneLoss(a), 1/2 rho(s) = a (sqrt(a^2 + s) - a). With w = 1/(v_max eps) and
//   a = sqrt(eps / v_max) this is exactly (sqrt(L^2 + eps^2) - eps) / v_max, the smoothed
//   flight time of the other backends: the robust loss turns a squared length back into a
//   length, and Ceres' loss corrector then solves the sum of lengths by iteratively
//   reweighted least squares (weights ~ 1 / L, as in Weiszfeld's algorithm).
// - Group g: residual r = sqrt(2 hover_g(q)), so 1/2 r^2 = hover_g; Jacobian grad / r.
// - Range constraint: quadratic hinge penalty r = sqrt(mu) max(0, |q - w|^2 / R^2 - 1),
//   with mu raised by 100x per round (1e2 .. 1e10, warm-started) until the largest
//   violation is below 1e-6 (about 1e-4 m, half the repair's range slack of 1e-6 R; the
//   violation falls about 100x per round, 1e-7 after mu = 1e8): a penalty, not a
//   parametrisation, because a point is held by the intersection of several discs, which has
//   no simple chart.
// - Flight box: Ceres parameter bounds (projected Levenberg-Marquardt steps).
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>

#include "refine/problem.hpp"

namespace tdctm::refine::detail {

namespace {

struct LegCost {
  double sqrt_w;
  template <class T>
  bool operator()(const T* a, const T* b, T* r) const {
    for (int c = 0; c < 3; ++c) r[c] = sqrt_w * (b[c] - a[c]);
    return true;
  }
};

struct StartLegCost {
  double sqrt_w;
  Vec3 s;
  template <class T>
  bool operator()(const T* b, T* r) const {
    r[0] = sqrt_w * (b[0] - s.x);
    r[1] = sqrt_w * (b[1] - s.y);
    r[2] = sqrt_w * (b[2] - s.z);
    return true;
  }
};

class HoverCost final : public ceres::SizedCostFunction<1, 3> {
 public:
  HoverCost(const Problem& p, int g) : p_(p), g_(g) {}
  bool Evaluate(double const* const* x, double* r, double** jac) const override {
    const Vec3 q{x[0][0], x[0][1], x[0][2]};
    double g3[3];
    const double h = p_.group_hover(g_, q, jac && jac[0] ? g3 : nullptr);
    if (!std::isfinite(h) || !(h > 0)) return false;  // singular group: step rejected
    r[0] = std::sqrt(2 * h);
    if (jac && jac[0])
      for (int c = 0; c < 3; ++c) jac[0][c] = g3[c] / r[0];
    return true;
  }

 private:
  const Problem& p_;
  int g_;
};

class RangePenalty final : public ceres::SizedCostFunction<1, 3> {
 public:
  RangePenalty(Vec3 w, double r2, const double* sqrt_mu) : w_(w), r2_(r2), sqrt_mu_(sqrt_mu) {}
  bool Evaluate(double const* const* x, double* r, double** jac) const override {
    const Vec3 d = Vec3{x[0][0], x[0][1], x[0][2]} - w_;
    const double c = dot(d, d) / r2_ - 1;
    const bool on = c > 0;
    r[0] = on ? *sqrt_mu_ * c : 0.0;
    if (jac && jac[0]) {
      const double s = on ? *sqrt_mu_ * 2 / r2_ : 0.0;
      jac[0][0] = s * d.x;
      jac[0][1] = s * d.y;
      jac[0][2] = s * d.z;
    }
    return true;
  }

 private:
  Vec3 w_;
  double r2_;
  const double* sqrt_mu_;  // shared by all penalties, raised between rounds
};

}  // namespace

BackendReport solve_ceres(const Problem& p, std::vector<double>& x, const RefineOptions& o) {
  BackendReport r;
  const int n = p.num_points();
  const double v = p.v_max(), eps = p.smoothing_m();
  const double sqrt_w = std::sqrt(1 / (v * eps)), a = std::sqrt(eps / v);
  double sqrt_mu = 0;

  ceres::Problem::Options po;
  ceres::Problem problem(po);
  for (int k = 0; k < n; ++k) {
    problem.AddParameterBlock(&x[3 * k], 3);
    for (int c = 0; c < 3; ++c) {
      problem.SetParameterLowerBound(&x[3 * k], c, p.lower()[3 * k + c]);
      problem.SetParameterUpperBound(&x[3 * k], c, p.upper()[3 * k + c]);
    }
  }
  for (int k = 0; k < n; ++k) {
    if (k == 0) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<StartLegCost, 3, 3>(new StartLegCost{sqrt_w, p.start()}),
          new ceres::SoftLOneLoss(a), &x[0]);
    } else {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<LegCost, 3, 3, 3>(new LegCost{sqrt_w}),
          new ceres::SoftLOneLoss(a), &x[3 * k - 3], &x[3 * k]);
    }
  }
  if (p.has_hover())
    for (int g = 0; g < static_cast<int>(p.groups().size()); ++g)
      problem.AddResidualBlock(new HoverCost(p, g), nullptr, &x[3 * p.groups()[g].point]);
  for (const auto& c : p.constraints())
    problem.AddResidualBlock(new RangePenalty(p.gt(c.gt), c.r2, &sqrt_mu), nullptr,
                             &x[3 * c.point]);

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.num_threads = 1;
  so.max_num_iterations = o.max_iterations;
  so.function_tolerance = 1e-4 * o.tolerance;
  so.parameter_tolerance = o.tolerance;
  so.gradient_tolerance = 1e-12;
  if (o.time_limit_s > 0) so.max_solver_time_in_seconds = o.time_limit_s;

  std::vector<double> c(p.num_constraints());
  int rounds = 0;
  for (double mu = 1e2; mu <= 1e10 * 1.5; mu *= 100) {
    sqrt_mu = std::sqrt(mu);
    ceres::Solver::Summary s;
    ceres::Solve(so, &problem, &s);
    ++rounds;
    r.iterations += s.num_successful_steps + s.num_unsuccessful_steps;
    p.evaluations += std::max(0, s.num_residual_evaluations);
    r.message = "ceres: " + s.message;
    switch (s.termination_type) {
      case ceres::CONVERGENCE:
        r.status = "converged";
        break;
      case ceres::NO_CONVERGENCE:
        r.status = s.total_time_in_seconds >= so.max_solver_time_in_seconds ? "time_limit"
                                                                            : "iteration_limit";
        break;
      default:
        r.status = "failed";
    }
    if (r.status == "failed" || r.status == "time_limit") break;
    p.constraint_values(x.data(), c.data(), nullptr);
    const double viol = c.empty() ? 0.0 : *std::max_element(c.begin(), c.end());
    // Half the repair's range slack (c ~ 2 dR / R, slack dR = 1e-6 R): further rounds would
    // stop on the parameter tolerance anyway (a 1e-5 m step is 1e-9 of |x|).
    if (viol <= 1e-6) break;
  }
  r.message += " (" + std::to_string(rounds) + " penalty round" + (rounds > 1 ? "s" : "") + ")";
  return r;
}

}  // namespace tdctm::refine::detail
