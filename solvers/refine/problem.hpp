// The smooth refinement problem shared by every backend (internal to solvers/refine): values
// and exact gradients of the objective (smoothed flight + zero-forcing hover of fixed groups)
// and of the range constraints. Variables x = (q_0.x, q_0.y, q_0.z, q_1.x, ...), in metres.
#pragma once
#include <complex>
#include <string>
#include <vector>

#include "refine/refine.hpp"

namespace tdctm::refine::detail {

using cd = std::complex<double>;

// A zero-forcing group: GTs served together from one point.
struct Group {
  int point = 0;
  std::vector<int> gts;
};

// Range constraint c = |q_point - w_gt|^2 / r2 - 1 <= 0, r2 <= R^2 (the driver shrinks it
// for a GT whose line of sight was lost at the previous solution).
struct RangeConstraint {
  int point = 0;
  int gt = 0;
  double r2 = 0;
};

class Problem {
 public:
  // One range constraint per (point, GT) of `in`, in that order, with squared radii r2 (empty:
  // R^2 for all).
  Problem(const env::World& world, const RefineInput& in, const RefineOptions& o,
          std::vector<Group> groups, const std::vector<double>& r2 = {});

  int num_points() const { return n_; }
  int num_vars() const { return 3 * n_; }
  int num_constraints() const { return static_cast<int>(cons_.size()); }
  const std::vector<RangeConstraint>& constraints() const { return cons_; }
  const std::vector<Group>& groups() const { return groups_; }
  const Vec3& start() const { return start_; }
  Vec3 gt(int k) const { return world_->city.gt(k); }
  double v_max() const { return v_; }
  double smoothing_m() const { return eps_; }
  bool has_hover() const { return hover_; }
  const double* lower() const { return lo_.data(); }
  const double* upper() const { return hi_.data(); }

  // Objective (s) at x; grad (num_vars, may be null) receives its gradient. Returns +inf when
  // a group's Gram matrix is numerically singular (then grad is unspecified).
  double objective(const double* x, double* grad) const;
  // Smoothed flight time (s); adds its gradient into grad when given.
  double flight_time(const double* x, double* grad) const;
  // Hover time (s) of group g from q (the exact ZF value for that fixed group); its gradient
  // with respect to q into grad3 when given. +inf when singular.
  double group_hover(int g, const Vec3& q, double* grad3) const;
  // Constraint values c[num_constraints]; jac (3 per constraint, d c / d q_point) when given.
  void constraint_values(const double* x, double* c, double* jac) const;

  // Hessian of the Lagrangian obj_factor f + sum_j lambda_j c_j, lower triangle, for Ipopt:
  // 3 x 3 blocks on the diagonal (6 entries each, then) and below it between consecutive
  // points (9 each). Flight and constraint parts are analytic; the hover part is central
  // differences (step 1e-3 m) of its analytic gradient, symmetrised. False when a ZF group is
  // singular near x.
  int hessian_nnz() const { return n_ > 0 ? 6 * n_ + 9 * (n_ - 1) : 0; }
  void hessian_structure(int* row, int* col) const;
  bool hessian_values(const double* x, double obj_factor, const double* lambda,
                      double* values) const;

  // Evaluation counter (objective calls), for the reports.
  mutable long evaluations = 0;

 private:
  const env::World* world_;
  Vec3 start_;
  int n_ = 0;
  std::vector<Group> groups_;
  std::vector<RangeConstraint> cons_;
  std::vector<double> lo_, hi_;
  double v_ = 1, eps_ = 0.1;
  bool hover_ = true;
  std::vector<double> group_bits_;  // largest D_k among each group's GTs
  double bandwidth_hz_ = 1;
  double snr_c_los_ = 0;  // P/sigma^2 * C_los: rho1 = snr_c_los_ / d^2 with LoS
  int n_t_ = 1;
  // Workspace of group_hover (largest group x N_t); a Problem serves one thread.
  mutable std::vector<cd> h_, gram_, linv_, ginv_, p_, b_;
  mutable std::vector<double> dlna_, dth_;
};

// What a backend did.
struct BackendReport {
  int iterations = 0;
  std::string status = "converged";  // converged | iteration_limit | time_limit | failed
  std::string message;
};

// Each backend improves x (num_vars, in and out) from its value on entry. A backend never
// throws for a numerical outcome; x holds its last (or best) iterate.
BackendReport solve_ipopt(const Problem& p, std::vector<double>& x, const RefineOptions& o);
BackendReport solve_nlopt(const Problem& p, std::vector<double>& x, const RefineOptions& o,
                          bool derivative_free);
BackendReport solve_ceres(const Problem& p, std::vector<double>& x, const RefineOptions& o);

}  // namespace tdctm::refine::detail
