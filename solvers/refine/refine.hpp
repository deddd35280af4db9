// Refinement of an ordered list of hover points. Given the start, the hover
// points in flight order and the GTs each point must serve, moves the points continuously to
// shorten the mission: flight time (straight legs at v_max) plus hover time (docs/model.md section 5, los_only),
// while every GT keeps line of sight and an SNR margin over rho_th from its point.
//
// The problem (3 variables per point):
//   minimise   sum_legs (sqrt(L^2 + eps^2) - eps) / v_max  +  sum_groups hover_g(q_point(g))
//   subject to |q_k - w_j|^2 <= R^2  for every GT j of point k,  R = d_los 10^(-margin_db / 20)
//              0 <= x, y <= D,  z_min <= z <= z_max.
// d_los = ChannelModel::los_range_m(): in los_only mode rho1 = snr_scale C_los / d^2, so the
// disc is exactly the SNR constraint rho1 >= rho_th * margin on the line-of-sight side.
//
// Hover surrogate: the exact zero-forcing value of docs/model.md section 5.4 (rho2 = K_g / trace((H H^H)^-1),
// rows scaled by sqrt(P/sigma^2 gain), steering vectors of docs/model.md section 4) with an *analytic* gradient
// (d trace(G^-1) = -2 Re trace(H^H G^-2 dH)), for a grouping fixed during a solve: the docs/model.md section 5.3
// greedy grouping at the point where the solve starts (re-grouped at the solution, and solved
// again, up to `rounds` times). Why not the single-user MRT rate N_t rho1: a ZF group
// serves its K_g GTs at once, so the sum of single-user hovers overstates a group's hover by
// about K_g and pulls the point toward the GTs far more than the real cost does; and MRT ignores
// the angular separation that ZF pays for. The exact value costs O(K_g^2 N_t) per point.
// Line of sight is not differentiable: it is checked after each solve and repaired, and a GT
// that lost it gets a smaller disc in the next round.
//
// Reported costs are exact: flight from the true leg lengths, hover from channel::serve (the
// docs/model.md section 5.3 greedy grouping, channel::zf_group_snr per group) with the real LoS flags.
#pragma once
#include <string>
#include <vector>

#include "tdctm/env/world.hpp"
#include "tdctm/util/geometry.hpp"

namespace tdctm::refine {

struct RefineInput {
  Vec3 start;                         // UAV start (fixed)
  std::vector<Vec3> points;           // ordered hover points
  std::vector<std::vector<int>> gts;  // GTs each point must serve (indices into city.gts());
                                      // one list per point, each GT at most once overall
};

struct RefineOptions {
  // "ipopt": interior point (TNLP) with exact gradients, the Lagrangian's Hessian (see
  //   ipopt_hessian) and the range constraints as true constraints. The default: about 50
  //   Newton iterations per solve, exact on the constraints.
  // "nlopt": SLSQP (sequential quadratic programming, exact gradients, BFGS). Reaches the
  //   same optimum as Ipopt, but its dense O(n^3) subproblems make it about 10x slower at
  //   75 variables (25 points).
  // "nlopt_cobyla": COBYLA, derivative-free (linear models of objective and constraints).
  //   A check of the gradient-based results: it needs 10-20x the evaluations of SLSQP and, at
  //   75 variables, about 1 ms of its own work per evaluation; it usually stops on
  //   max_evaluations.
  // "ceres": the same problem as robust least squares: leg residuals sqrt(w)(q_k - q_{k-1})
  //   under a SoftLOne loss (which turns the squared length back into the smoothed length),
  //   hover residuals sqrt(2 hover), range constraints as quadratic hinge penalties of rising
  //   weight (continuation), box constraints as Ceres parameter bounds.
  std::string backend = "ipopt";
  // SNR margin (dB) each GT keeps over rho_th at its point. 0 puts GTs exactly on the wake-up
  // edge (any rounding or model mismatch loses them); larger shrinks every disc.
  double margin_db = 1.0;
  // Iterations per solve for Ipopt and Ceres (per penalty round for Ceres).
  int max_iterations = 200;
  // Objective evaluations per solve for the NLopt backends (NLopt counts evaluations, not
  // iterations). SLSQP converges in about 250-450 per solve (15-25 points); COBYLA does not.
  int max_evaluations = 5000;
  // Convergence tolerance: Ipopt's tol (scaled KKT error); for NLopt and Ceres the relative
  // change of the points (xtol_rel, parameter_tolerance), with 1e-4 of it as the relative
  // change of the cost (ftol_rel, function_tolerance): near an optimum the cost moves with the
  // square of the step, so a cost test alone stops millimetres short. Tighter costs
  // iterations for sub-millimetre moves.
  double tolerance = 1e-8;
  // Leg length smoothing eps (m): L is replaced by sqrt(L^2 + eps^2) - eps, differentiable at
  // L = 0 (two points merging, common when neighbouring GTs share a disc intersection). Its
  // curvature there is 1 / (v_max eps): at 0.1 m Ipopt ran out of 200 iterations on a 25-point
  // route, at 1 m it converged in about 50. The bias is below eps / v_max per leg (0.05 s).
  double smoothing_m = 1.0;
  // Hover term: "zf" (exact zero-forcing value, analytic gradient) or "none" (flight only:
  // the shortest route through the discs).
  std::string hover = "zf";
  // Solves at most this many times. After each solve and repair, a GT that lost LoS at its
  // point gets its disc shrunk to its distance from the repaired point (closer means a steeper,
  // more often clear, line of sight), the GTs are re-grouped (docs/model.md section 5.3) at the repaired points,
  // and the problem is solved again from there; stops early when nothing changed. The best
  // repaired route of all rounds is returned. 1 = solve, repair, done.
  int rounds = 4;
  // Ipopt's Hessian: "exact" (analytic, with central differences of the analytic hover
  // gradient: Newton steps, few iterations) or "limited-memory" (L-BFGS: cheaper iterations,
  // many more of them, and at each one Ipopt 3.11's fixed MUMPS cost of about 3 ms).
  std::string ipopt_hessian = "exact";
  // Time limit of one solve (s); 0 = none. Wall clock for NLopt and Ceres; CPU time for Ipopt
  // (3.11 has no wall-clock limit).
  double time_limit_s = 0;

  std::string validate() const;  // empty = ok, else names the option, its value and the bound
};

// The exact cost of a route (docs/model.md section 5 and 6, los_only).
struct RouteCost {
  double length_m = 0;
  double flight_s = 0;          // sum of L / v_max
  double flight_stepped_s = 0;  // sum of ceil(L / (v_max delta_ft)) delta_ft
  double hover_s = 0;           // sum over points of channel::serve on the point's GTs
  // Broken constraints: GTs without LoS or outside the margin-reduced range at their point,
  // plus points outside the flight box or inside a building.
  int violations = 0;
  double total_s() const { return flight_s + hover_s; }
  double stepped_total_s() const { return flight_stepped_s + hover_s; }
};

RouteCost evaluate(const env::World& world, const Vec3& start, const std::vector<Vec3>& points,
                   const std::vector<std::vector<int>>& gts, double margin_db);

struct RefineResult {
  std::vector<Vec3> points;
  // Exact mission cost (flight L / v_max + exact hover) before and after. After <= before
  // whenever the violations do not drop (the guard below).
  double cost_before_s = 0, cost_after_s = 0;
  // The same with stepped flight (ceil(L / (v_max delta_ft)) delta_ft per leg).
  double stepped_cost_before_s = 0, stepped_cost_after_s = 0;
  double hover_before_s = 0, hover_after_s = 0;
  // The backend's objective (smoothed flight + ZF hover of the fixed groups, LoS assumed) at
  // its own points after the first solve, before any repair: the same problem for every
  // backend, so this compares the solvers; cost_after_s also depends on the repairs.
  double objective_s = 0;
  int violations_before = 0, violations_after = 0;
  int iterations = 0;   // backend iterations over all solves (NLopt: evaluations)
  int evaluations = 0;  // objective calls (value, or value and gradient) over all solves;
                        // Ceres: residual evaluations
  int solves = 0;       // rounds actually solved
  double wall_s = 0;    // whole call: grouping, solves, repair, guard
  double solve_s = 0;   // inside the backends only
  std::string backend;
  // "converged", "iteration_limit", "time_limit" or "failed" (of the last solve).
  std::string status;
  std::string message;  // the backend's own words, and what the guard did
  // Repairs over all rounds: a point moved back toward where its round started (bisection
  // along the segment) because a GT lost LoS or range, or the point entered a building.
  int repaired = 0;
  // 1: the points are a round's repaired solution. When every round's route is worse than the
  // input on either exact cost (possible through regrouping, LoS repair or flight steps), the
  // guard tries 1/2, 1/4, 1/8 of the first round's move, then returns the input (0).
  double kept_fraction = 1;
};

// Refines in.points. Throws std::invalid_argument on invalid options (validate()) or input
// (sizes differ, a GT index out of range or repeated, a coordinate not finite). Expected
// outcomes (no convergence, a solver failure) are reported in status, never thrown.
// Thread-safe except that Ipopt solves are serialised (its MUMPS linear solver is not
// thread-safe in Ipopt 3.11).
RefineResult refine(const env::World& world, const RefineInput& in, const RefineOptions& o);

}  // namespace tdctm::refine
