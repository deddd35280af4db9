// Ant Colony System (Dorigo & Gambardella, IEEE TEC 1997) and, as a variant, MAX-MIN Ant
// System (Stuetzle & Hoos, FGCS 2000) for the open path from a fixed start through every
// point of a plan::CostMatrix (index 0 = start, no return edge). A pure routing algorithm: the
// solver adapter that turns a scenario into a CostMatrix lives elsewhere.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "tdctm/plan/tour.hpp"

namespace tdctm::aco {

struct ColonyOptions {
  // "acs": pseudo-random-proportional rule (q0), local pheromone update (xi), global update by
  // the best-so-far ant only. "mmas": random-proportional rule (q0 and xi unused), evaporation
  // of every edge, deposit by the iteration-best ant (best-so-far every mmas_best_so_far_every
  // iterations), trails clamped to [tau_min, tau_max] and started at tau_max. MMAS explores
  // longer and usually wants a smaller rho (0.02) and more iterations.
  std::string variant = "acs";
  // Tours built per iteration. More ants sample more per iteration at a linear cost; ACS's
  // authors used 10, 20 is a robust middle for tens of points.
  int ants = 20;
  // Iteration cap (the other budget is should_stop). 0 returns the nearest-neighbour tour.
  int iterations = 200;
  // Exponent of the pheromone in the choice weight tau^alpha * eta^beta. ACS uses 1; larger
  // values converge faster and stagnate sooner.
  double alpha = 1.0;
  // Exponent of the heuristic eta = 1 / cost. 2..5 makes ants greedy toward near points and
  // converge fast; 0 turns the heuristic off (choices by pheromone only, slower to learn).
  double beta = 3.0;
  // Global evaporation in (0, 1]: weight of the new deposit. Large values follow the latest
  // best tour closely (fast, greedy); small values remember longer (slow, more robust).
  double rho = 0.1;
  // ACS local evaporation in [0, 1]: each traversed edge moves toward tau0 by this fraction,
  // which pushes later ants of the same iteration off the same path. 0 disables it.
  double xi = 0.1;
  // ACS exploitation probability in [0, 1]: take the best edge with probability q0, sample
  // otherwise. High q0 concentrates the search around the best tour; 0 = pure sampling.
  double q0 = 0.9;
  // Candidate list size: the nearest `candidates` points of each node are tried first; the
  // others only when all candidates are visited. Smaller = faster steps, risk of missing
  // long but necessary edges; 15 is the usual choice for TSP.
  int candidates = 15;
  // Improve each iteration's best ant by the tour module's local search before the global
  // update (2-opt only by default). Much better tours per iteration at O(n^2) per sweep.
  bool local_search = false;
  plan::LocalSearchOptions local_search_options = {.two_opt = true, .or_opt = false};
  // MMAS only: probability that the best-so-far tour is rebuilt at convergence, which sets
  // tau_min = tau_max (1 - pbest^(1/n)) / ((n/2 - 1) pbest^(1/n)). Smaller = wider trail
  // limits, more exploration. In (0, 1).
  double mmas_pbest = 0.05;
  // MMAS only: every this many iterations the best-so-far ant deposits instead of the
  // iteration best. Small = more exploitation. >= 1.
  int mmas_best_so_far_every = 10;
  // Seed of the whole run: equal options, costs and seed give an equal result.
  std::uint64_t seed = 1;

  std::string validate() const;  // empty = ok, else names the option, its value and the range
};

enum class ColonyStatus {
  kCompleted,  // all iterations done
  kStopped,    // should_stop returned true before the iteration cap
};

struct ProgressPoint {
  int iteration = 0;       // 0 = the nearest-neighbour start
  double best_cost = 0.0;  // best cost so far
  double elapsed_s = 0.0;  // since the start of solve_colony
};

struct ColonyResult {
  ColonyStatus status = ColonyStatus::kCompleted;
  std::vector<int> order;  // best permutation of the points found
  double cost = 0.0;       // open_path_cost of order
  int iterations = 0;      // iterations done
  double tau0 = 0.0;       // initial pheromone used
  double elapsed_s = 0.0;
  // Best cost so far: at iteration 0 (nearest neighbour), at each iteration that improved it,
  // and at the last iteration done. Non-increasing in best_cost.
  std::vector<ProgressPoint> progress;
};

// Runs the colony. should_stop (may be empty) is polled once before every iteration: return
// true to end the run (time budget, user interrupt); the best tour so far is returned. The
// result is never worse than the nearest-neighbour tour. With n <= 1 there is nothing to
// choose: the trivial order is returned at once (iterations = 0). Allocates only before the
// first iteration. Throws std::invalid_argument if options.validate() is not empty.
ColonyResult solve_colony(const plan::CostMatrix& cost, const ColonyOptions& options = {},
                          const std::function<bool()>& should_stop = {});

}  // namespace tdctm::aco
